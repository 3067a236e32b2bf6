"""The catch task (Sec. 3.1, Appendix D) as a PettingZoo ``ParallelEnv`` of one scene.

``parallel_env(**kwargs)`` wraps ``catch_env.CatchEnv(num_envs=1)``, which keeps every rule
of the task (``task.py``, ``rewards.py``); this module only translates between the kit's
batched dialect (dicts of (1, d) arrays, auto-reset) and the Parallel API that MARL
libraries read: per-agent dicts, Gymnasium ``Box`` spaces, an episode that ends its agents
until ``reset``. The agents are Team A's ``drone`` and ``arm`` and, for HARL-AC, Team B's
``wind``; the DR and Baseline SS4 winds (Sec. 4.1, 5.2) are stochastic, with no agent.

The wind agent holds each action for ``wind_decision_steps`` control steps (``decisions.py``);
only its action at a decision step has an effect. ``wind_acts`` says how a library sees that:
"every_step" (the default, PettingZoo's usual agent that acts at every step: between
decisions its action is ignored, ``infos[agent]["wind_decides"]`` tells which steps count, and
its reward is each step's r_B) or "decisions" (the wind is in ``agents``, and its observation,
reward and info in ``step``'s dicts, only when its next action counts, and at an episode's
end; its reward is r_B summed over the steps since its last decision, the semi-MDP Team B
learns in the kit). In both, ``terminations`` and ``truncations`` name every agent at every
step, the episode's one end; PettingZoo's ``parallel_api_test`` takes an agent that leaves
``agents`` for a dead one, so it passes "every_step" only.

``infos[agent]`` holds numbers only, at ``reset`` and every ``step``, so that a library can
stack them (TorchRL takes its info spec from ``reset``): ``success``, ``crash``, ``timeout``,
``nonfinite`` (bool, the outcome of the step; all False while the episode runs),
``crash_cause`` (int, ``CRASH_CAUSES[k]``: 0 none, 1 bounds, 2 deck, 3 arm, 4 flip),
``wind_decides`` (bool, HARL-AC: the wind's next action counts) and ``team_state`` (the
agent's team's critic input, ``team_state``). ``outcome(info)`` names the outcome;
``reward_terms(agent)`` gives the weighted reward terms of the agent's last reward (Table 4;
they sum to it), kept out of the infos, where they cost TorchRL's wrapper about half its frames
per second (docs/ecosystem.md).

An action outside its box is clipped to [-1, 1], as ``CatchEnv`` does (DESIGN 12): RL
libraries send Gaussian draws. An action of the wrong shape, a non-finite one, an unknown
agent and ``step`` after the episode ended are one-line errors; the action of a known agent
that does not act now is ignored (TorchRL sends every agent's).

| paper (Sec. 3.1, App. D)            | here                                   | size |
|-------------------------------------|----------------------------------------|------|
| Team A: drone, arm                  | agents ``drone``, ``arm``; reward r_A  | obs 23 / 37, actions 4 / 6 |
| Team B: wind (HARL-AC only)         | agent ``wind``; reward r_B             | obs 19, actions 3 |
| named observation / action fields   | ``OBS_SLICES[agent]``, ``ACT_SLICES[agent]`` | slices |
| Team A critic input (drone ++ arm ++ clock) | ``state()``, ``team_state("A")``, ``state_space`` | 62 |
| Team B critic input (wind ++ clock) | ``team_state("B")``                    | 21 |
| success, crash / 250-step time-out  | ``terminations`` / ``truncations``     | - |
| weighted reward terms (Table 4)     | ``reward_terms(agent)`` (the agent's team's) | - |
"""

import numbers
import time

import gymnasium
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

import catch_env as ce
import replay
from config import BASELINE_SIGMA, BASELINE_STAGE, TrainConfig, critic_dims, critic_obs
from constants import CONTROL_DT_S
from curriculum import NUM_STAGES
from rewards import TEAM_A_TERMS, TEAM_B_TERMS

OBS_SLICES = {"drone": ce.DRONE_OBS, "arm": ce.ARM_OBS, "wind": ce.WIND_OBS}
ACT_SLICES = {"drone": ce.DRONE_ACT, "arm": ce.ARM_ACT, "wind": ce.WIND_ACT}
OBS_DIMS = {"drone": ce.DRONE_OBS_DIM, "arm": ce.ARM_OBS_DIM, "wind": ce.WIND_OBS_DIM}
TEAM = {"drone": "A", "arm": "A", "wind": "B"}
TEAM_TERMS = {"A": TEAM_A_TERMS, "B": TEAM_B_TERMS}
OUTCOMES = ("success", "crash", "timeout", "nonfinite")  # bool infos; ``outcome(info)`` names the True one
CRASH_CAUSES = ce.CRASH_CAUSES  # infos[agent]["crash_cause"] indexes it
WIND_ACTS = ("every_step", "decisions")
RENDER_MODES = ("human", "rgb_array")
# Implementation detail: observations, states and spaces are float32, the dtype the MARL
# libraries' networks take; CatchEnv computes in float64 and each value is cast once.
DTYPE = np.float32


def parallel_env(**kwargs):
    """The catch task as a PettingZoo ParallelEnv (``CatchParallelEnv``'s keyword arguments)."""
    return CatchParallelEnv(**kwargs)


def outcome(info):
    """The outcome an info dict reports, one of ``OUTCOMES``, or None while the episode runs.
    Reads this env's infos and a library's record of them (numbers: 1.0 for True)."""
    return next((k for k in OUTCOMES if info[k]), None)


class CatchParallelEnv(ParallelEnv):
    """One scene of the catch task behind PettingZoo's Parallel API (module docstring)."""

    metadata = {"name": "harlac_catch_v0", "render_modes": list(RENDER_MODES),
                "render_fps": round(1.0 / CONTROL_DT_S), "is_parallelizable": True}

    def __init__(self, method="harl-ac", stage=NUM_STAGES - 1, sigma=None,
                 wind_decision_steps=TrainConfig.wind_decision_steps, wind_acts="every_step", render_mode=None):
        """``method``: harl-ac (the wind is an agent), dr or baseline-ss4 (a stochastic wind);
        ``stage``: the curriculum stage of Table 1 (default 3, the full task); ``sigma``: the
        Dryden intensity (default the stage's, Table 1; baseline-ss4 plays stage 3 at sigma 4
        only); ``wind_decision_steps``: how often the wind agent acts (harl-ac; default the
        training runs' 25); ``wind_acts``: "every_step" or "decisions", when the wind agent is
        asked for an action (module docstring); ``render_mode``: None, "rgb_array" (PyBullet's
        TinyRenderer, as ``play`` draws) or "human" (PyBullet's window at real time)."""
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode must be None or one of {RENDER_MODES}; got {render_mode!r}.")
        if wind_acts not in WIND_ACTS:
            raise ValueError(f"wind_acts must be one of {WIND_ACTS}; got {wind_acts!r}.")
        if sigma is not None and not (isinstance(sigma, numbers.Real) and np.isfinite(sigma) and sigma >= 0):
            raise ValueError(f"sigma must be a finite Dryden intensity >= 0 (m/s) or None; got {sigma!r}.")
        if method == "baseline-ss4":
            if (stage, sigma) not in ((BASELINE_STAGE, None), (BASELINE_STAGE, BASELINE_SIGMA)):
                raise ValueError(f"method 'baseline-ss4' plays stage {BASELINE_STAGE} at sigma {BASELINE_SIGMA} "
                                 f"(DESIGN 7); got stage {stage}, sigma {sigma}: use method='dr' for another.")
            sigma = BASELINE_SIGMA
        self._env = ce.CatchEnv(1, stage=stage, method=method, seed=None, sigma=sigma, gui=render_mode == "human",
                                wind_decision_steps=wind_decision_steps)
        self.method, self.stage, self.sigma, self.render_mode = method, stage, self._env.sigma, render_mode
        self.wind_acts = wind_acts
        self.possible_agents = ["drone", "arm"] + (["wind"] if method == "harl-ac" else [])
        self.agents = []
        self.observation_spaces = {a: spaces.Box(-np.inf, np.inf, (OBS_DIMS[a],), DTYPE) for a in self.possible_agents}
        self.action_spaces = {a: spaces.Box(-1.0, 1.0, (ce.ACT_DIMS[a],), DTYPE) for a in self.possible_agents}
        dims = critic_dims(critic_sees_clock=True)
        self.team_state_spaces = {k: spaces.Box(-np.inf, np.inf, (dims[k],), DTYPE)
                                  for k in sorted({TEAM[a] for a in self.possible_agents})}
        self.state_space = self.team_state_spaces["A"]
        self._obs = self._clock = None  # the batched obs the agents see now (an ended episode's last), its clock
        self._next_obs = None  # the first obs of the episode CatchEnv began when one ended
        self._held = None  # the wind's reward and terms summed since it last reported
        self._terms = {}  # agent -> the weighted reward terms of its last reward
        self._marker = None if render_mode is None else replay.decorate(self._env)

    # ----------------------------------------------------------------- spaces
    def _known(self, agent):
        if agent not in self.possible_agents:
            raise KeyError(f"unknown agent {agent!r}; the agents of this {self.method} env are "
                           f"{', '.join(self.possible_agents)}.")
        return agent

    def observation_space(self, agent):
        return self.observation_spaces[self._known(agent)]

    def action_space(self, agent):
        return self.action_spaces[self._known(agent)]

    # ----------------------------------------------------------------- the Parallel API
    def reset(self, seed=None, options=None):
        """A new episode; ``reset(seed=k)`` always gives the same one, ``reset()`` continues
        the random stream. ``options`` is accepted and unused. Returns (observations, infos)."""
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
                raise ValueError(f"seed must be a non-negative int or None; got {seed!r}.")
            self._env.rng = np.random.default_rng(seed)  # every draw of an episode comes from it
        if seed is None and self._next_obs is not None:
            self._obs = self._next_obs  # CatchEnv began this episode when the last one ended
        else:
            self._obs = self._env.reset()
        self._clock, self._next_obs = self._env.episode_clock(), None
        self.agents = self._acting()
        self._held, self._terms = dict.fromkeys(("reward", *TEAM_TERMS["B"]), 0.0), {}
        self._show()
        return self._observations(), self._infos(self.agents, dict.fromkeys(OUTCOMES, False) | {"crash_cause": 0})

    def step(self, actions):
        """One control step (0.02 s) of every live agent's action; returns observations,
        rewards, terminations, truncations and infos (module docstring: which agents they
        name). When the episode ends, every agent is done and leaves ``agents`` until ``reset``."""
        if not self.agents:
            raise RuntimeError("step() with no live agent: call reset() first (an ended episode ends every agent).")
        obs, rewards, terminated, truncated, info = self._env.step(self._batched(actions))
        ended = bool(terminated[0] or truncated[0])
        if ended:  # CatchEnv has already begun the next episode
            self._obs, self._clock, self._next_obs = info["final_obs"], info["final_clock"], obs
        else:
            self._obs, self._clock = obs, self._env.episode_clock()
        terms = {team: {k: float(info["reward_terms"][k][0]) for k in names} for team, names in TEAM_TERMS.items()}
        reward = {"A": float(rewards["A"][0]), "B": float(rewards["B"][0])}
        self.agents = [] if ended else self._acting()
        reported = self.agents if not ended else self.possible_agents
        if "wind" in self.possible_agents:  # the wind's reward and terms since it last reported (module docstring)
            this_step = {"reward": reward["B"], **terms["B"]}
            self._held = {k: self._held[k] + v for k, v in this_step.items()}
            if "wind" in reported:
                reward["B"], terms["B"] = self._held.pop("reward"), self._held
                self._held = dict.fromkeys(this_step, 0.0)
        flags = {k: bool(info[k][0]) for k in OUTCOMES} | {"crash_cause": int(info["crash_cause"][0])}
        self._terms.update({a: terms[TEAM[a]] for a in reported})
        self._show()
        return (self._observations(reported), {a: reward[TEAM[a]] for a in reported},
                {a: bool(terminated[0]) for a in self.possible_agents},
                {a: bool(truncated[0]) for a in self.possible_agents}, self._infos(reported, flags))

    def state(self):
        """The global state a centralised critic reads: Team A's critic input, ``team_state("A")``."""
        return self.team_state("A")

    def team_state(self, team):
        """Team ``team``'s ("A" or "B") critic input of the current (or just ended) step, as the
        kit's critics read it (``config.critic_obs`` with ``CatchEnv.episode_clock``): Team A's
        drone ++ arm observations ++ the clock (62-D), Team B's wind observation ++ the clock
        (21-D; a population of wind agents also reads its member, ``config.with_member``)."""
        if team not in self.team_state_spaces:
            raise KeyError(f"unknown team {team!r}; the teams of this {self.method} env are "
                           f"{', '.join(self.team_state_spaces)}.")
        return self._team_states()[team]

    def _team_states(self):
        """{team: its critic input} of the current step, both teams from one ``critic_obs``."""
        states = critic_obs(self._current("state"), self._clock)
        return {k: states[k][0].astype(DTYPE) for k in self.team_state_spaces}

    def reward_terms(self, agent):
        """The weighted reward terms (Table 4, its team's) of the last reward ``agent`` got, by
        name; they sum to that reward. Empty before its first reward of the episode."""
        return dict(self._terms.get(self._known(agent), {}))

    def render(self):
        """An RGB frame (H, W, 3) uint8 with render_mode="rgb_array"; with "human" the
        window shows every step by itself, at real time."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() without a render_mode: make the env with render_mode='rgb_array' "
                                  "or 'human'.")
            return None
        replay.place_goal_marker(self._env, self._marker, self._current("render"))
        return replay.render_frame(self._env) if self.render_mode == "rgb_array" else None

    def close(self):
        self._env.close()

    # ----------------------------------------------------------------- translation
    def _acting(self):
        """The agents asked for an action at the next step: all, or (``wind_acts="decisions"``)
        the wind only where its action counts."""
        if self.wind_acts == "decisions" and "wind" in self.possible_agents and not self._env.wind.decides()[0]:
            return ["drone", "arm"]
        return list(self.possible_agents)

    def _current(self, caller):
        if self._obs is None:
            raise RuntimeError(f"{caller}() before reset(): call reset() first.")
        return self._obs

    def _observations(self, agents=None):
        return {a: self._obs[a][0].astype(DTYPE) for a in (self.agents if agents is None else agents)}

    def _infos(self, agents, flags):
        """The numeric info of each of ``agents``: the step's outcome flags, the wind's decision
        flag and its team's state (module docstring)."""
        wind = {"wind_decides": bool(self._env.wind.decides()[0])} if "wind" in self.possible_agents else {}
        states = self._team_states()
        return {a: {**flags, **wind, "team_state": states[TEAM[a]]} for a in agents}

    def _show(self):
        if self.render_mode == "human":
            self.render()
            time.sleep(CONTROL_DT_S)

    def _batched(self, actions):
        """The acting agents' actions as CatchEnv's (1, d) arrays, after the checks; CatchEnv
        clips, and holds the wind's action where it does not decide (zeros stand in)."""
        for agent in actions:
            self._known(agent)
        batch = {a: np.zeros((1, ce.ACT_DIMS[a])) for a in self.possible_agents}
        for agent in self.agents:
            if agent not in actions:
                raise KeyError(f"actions has no {agent!r} entry: every live agent acts at each step "
                               f"({', '.join(self.agents)}).")
            a = np.asarray(actions[agent], dtype=float)
            if a.shape != self.action_spaces[agent].shape:
                raise ValueError(f"the action of {agent!r} has shape {a.shape}; expected "
                                 f"{self.action_spaces[agent].shape} ({', '.join(ACT_SLICES[agent])}).")
            if not np.isfinite(a).all():
                raise ValueError(f"the action of {agent!r} is not finite: {a.tolist()}.")
            batch[agent] = a[None]
        return batch
