"""One training iteration (Sec. 3.4-3.5, 4.1, Appendix B): ``Trainer``, which holds a run's envs,
teams, curricula and counters, and steps them.

One iteration: ``rollout_steps`` control steps of all ``num_envs`` envs (sampled actions),
GAE per team, one HAPPO update per team (stage 0: the drone alone), the feature normalisers
see the batch, then the finished episodes go to the stage curriculum (batches of 512). The
loop that runs iterations to a run's budget is ``train.train``.

| paper                                | code name                  |
|--------------------------------------|----------------------------|
| rollout of T steps x N envs          | ``Trainer.rollout``        |
| GAE, HAPPO update per team (App. B)  | ``Trainer.update``         |
| stage EMA, bidirectional sigma (3.4-3.5) | ``Trainer.advance_curriculum`` |
"""

import json
import os
import sys
from collections import deque

import numpy as np
import torch

import catch_env as ce
import networks
import runs
from config import (
    BASELINE_SIGMA,
    BASELINE_STAGE,
    actor_inputs,
    critic_dims,
    critic_obs,
    team_a_agents,
    team_b_agents,
    team_happo,
    wind_constants,
    wind_members,
)
from curriculum import StageCurriculum, authority_update, get_stage, sigma_update
from decisions import held_action_steps
from exposure import Exposure
from happo import Team, gae, happo_update, load_fitting
from progress import WINDOW_EPISODES, mean_terms
from search import MemberSearch


SNAPSHOT_STAGE = 3  # the stage whose actors are snapshotted every ``snapshot_every`` env steps


def bootstraps_time_outs(cfg):
    """Whether a time-out bootstraps the value of the episode's last state (DESIGN 4).

    A critic that does not see time (the paper's 60-D and 19-D inputs) faces a task whose
    time limit it cannot observe, so a time-out is a truncation: the value goes on past it
    (Pardo et al. 2018, "Time limits in reinforcement learning"). A critic that reads the
    episode clock (``critic_sees_clock``) learns the time-limited task itself, in which the
    last step is terminal: there V(final obs, clock = 1) would be a state no critic ever
    trained on, and the return after a time-out is 0 (``TrainConfig.terminal_time_outs``, on by
    default; runs whose config.json lacks it were trained with time-outs bootstrapped).
    """
    return not (cfg.critic_sees_clock and cfg.terminal_time_outs)


def passes_multiple(step, stride, every):
    """Whether a count that went from ``step - stride`` to ``step`` passed a multiple of ``every``."""
    return step // every > (step - stride) // every


def on_decisions(fn, rows, *tensors):
    """``fn(*tensors)`` (one row per sample of a (T * N) rollout) at the samples ``rows`` alone
    (``networks.on_rows``), NaN at the others: what a held wind needs at its decisions only."""
    out = networks.on_rows(fn, rows, *tensors)
    full = torch.full((len(tensors[0]), *out.shape[1:]), float("nan"))
    full[torch.from_numpy(rows)] = out
    return full


class Trainer:
    """Holds the envs, the teams, the curricula and the run folder of one training run."""

    def __init__(self, cfg):
        self.cfg = cfg
        torch.manual_seed(cfg.seed)
        torch.set_num_threads(cfg.torch_threads)
        self.gen = torch.Generator().manual_seed(cfg.seed)
        self.adversarial = cfg.method == "harl-ac"
        self.bidirectional = cfg.sigma_rule == "bidirectional"  # Sec. 3.5's rule moves sigma (else Table 1's)
        team_a = team_a_agents(cfg.drone_sees_ee_velocity)
        self.members = wind_members(cfg) if self.adversarial else 1  # wind agents: a population if > 1
        dims = critic_dims(cfg.critic_sees_clock, self.members)
        self.teams = {"A": Team("A", team_a, dims["A"], cfg.team_a_happo)}
        if self.adversarial:
            self.teams["B"] = Team("B", team_b_agents(self.members), dims["B"], team_happo(cfg, "B"))
        self.curriculum = None if cfg.method == "baseline-ss4" else StageCurriculum(retreat_rule=cfg.retreat_rule)
        self.stage = BASELINE_STAGE if self.curriculum is None else self.curriculum.stage
        self.sigma = BASELINE_SIGMA if self.curriculum is None else get_stage(self.stage).sigma
        self.moves_authority = cfg.authority_rule == "bidirectional"  # the rule moves the wind's authority
        self.authority = 0.0 if self.moves_authority else 1.0  # its level (config.wind_constants)
        self.env = ce.CatchEnv(cfg.num_envs, stage=self.stage, method=cfg.method, seed=cfg.seed, sigma=self.sigma,
                               wind_constants=wind_constants(cfg, self.authority),
                               wind_decision_steps=cfg.wind_decision_steps)
        self.holds = {"B"} if self.adversarial and cfg.wind_decision_steps > 1 else set()  # decisions.py
        self.iteration, self.env_step = 0, 0
        self.window = deque(maxlen=WINDOW_EPISODES)
        self.exposure = Exposure(ce.CONTROL_DT_S)  # Sec. 5.1: what Team A was exposed to, per stage
        self.stopped = False  # set by train(): True if a Ctrl-C ended the run before its budget
        self.frozen = set()  # teams that act at their means and do not learn (``attack.py``)
        self.search = MemberSearch(self.members, cfg.wind_search_every, cfg.wind_search_margin, cfg.seed) \
            if cfg.wind_search == "exploit" else None  # the wind population's exploit / explore (search.py)
        self.search_log = {}  # the last iteration's search check, for progress.csv

    # ------------------------------------------------------------- acting
    def wind_acts(self):
        """(N,) bool: the envs whose wind action counts at the next step (``AdversarialWind.decides``),
        none where the stage has no wind; None where the wind takes a new action every step."""
        if not self.holds:
            return None
        return self.env.wind.decides() & get_stage(self.stage).adversary

    def act(self, obs, deterministic=False, acts=None):
        """Every agent's action for a dict of (N, obs) arrays: sampled, or the mean.

        A wind that holds its action (``holds``) runs its actor only in the envs where it decides
        (``wind_acts``); the others get the held action, which the wind model uses there anyway.
        Its noise is drawn for every env as before, so the random stream the next step's actors
        draw from is what computing every env would leave (``networks.Actor.sample_rows``).
        ``acts``: ``wind_acts()`` already read for this step (the rollout keeps it)."""
        acts, actions = self.wind_acts() if acts is None else acts, {}
        for k, team in self.teams.items():
            for name, actor in team.actors.items():
                x, det = torch.as_tensor(obs[name], dtype=torch.float32), deterministic or k in self.frozen
                if k in self.holds:
                    held, rows = self.env.wind.held.astype(np.float32), np.flatnonzero(acts)  # (N, 3), (R,)
                    held[rows] = actor.sample_rows(x, rows, det).numpy()
                    actions[name] = held
                else:
                    actions[name] = actor.sample(x, det).numpy()
        return actions

    @torch.no_grad()
    def evaluate(self, batch):
        """Log-probs of the taken actions and team values, batched over the whole rollout.

        The policy and critic do not change during a rollout, so computing them here in one
        pass over (T * N) samples gives the same numbers as step by step, for a fraction of
        the cost.
        """
        flat = lambda x: torch.as_tensor(x.reshape(-1, x.shape[-1]), dtype=torch.float32)  # noqa: E731
        shape = batch["done"].shape  # (T, N)
        rows = np.flatnonzero(batch["acts"]) if self.holds else None  # the held wind's decisions, in T * N
        at_rows = lambda fn, k, *x: fn(*x) if k not in self.holds else on_decisions(fn, rows, *x)  # noqa: E731
        for k, team in self.teams.items():
            for name, actor in team.actors.items():
                logp = at_rows(actor.log_prob, k, flat(batch["obs"][name]), flat(batch["act"][name]))
                batch["logp"][name] = logp.numpy().reshape(shape)
        if "B" in self.teams and get_stage(self.stage).adversary:  # the adversary's state (adversary.py)
            mean = at_rows(self.teams["B"].actors["wind"].mean, "B", flat(batch["obs"]["wind"]))
            batch["wind_mean"] = mean.numpy().reshape(*shape, -1)  # (T, N, 3)
        for k, team in self.teams.items():
            batch["value"][k] = at_rows(team.critic.value, k, flat(batch["critic_obs"][k])).numpy().reshape(shape)
            last = team.critic.value(flat(batch["last_critic_obs"][k])).numpy()
            boot = np.zeros(shape, dtype=np.float32)
            t_idx, n_idx = np.nonzero(batch["truncated"])
            if len(t_idx) and bootstraps_time_outs(self.cfg):  # from the episode's last observation (DESIGN 4)
                boot[t_idx, n_idx] = team.critic.value(flat(batch["final_critic_obs"][k])).numpy()
            if k in self.holds:  # a held wind action: one sample per decision (decisions.py)
                (batch["team_reward"][k], batch["team_done"][k], batch["next_value"][k],
                 batch["learn"][k]) = held_action_steps(batch["reward"][k], batch["done"], boot, batch["value"][k],
                                                        last, batch["decides"], batch["last_decides"])
                continue
            following = np.concatenate([batch["value"][k][1:], last[None]], axis=0)  # V(s_{t+1})
            batch["next_value"][k] = np.where(batch["done"] > 0, boot, following)

    # ------------------------------------------------------------- one iteration
    def rollout(self, obs):
        """T control steps of every env; returns the batch (numpy, (T, N, ...)), outcomes, obs.

        Only what must be done step by step is: acting, stepping, and keeping what the step
        returned; the actors' and critics' inputs are assembled once, from the stacked
        observations, and ``evaluate`` then computes log-probs and values in one pass.
        """
        T, clocked, bootstrapping = self.cfg.rollout_steps, self.cfg.critic_sees_clock, bootstraps_time_outs(self.cfg)
        agents = [a for t in self.teams.values() for a in t.actors]
        obs_buf, act_buf = {k: [] for k in obs}, {a: [] for a in agents}
        rew_buf, final_cobs, clock_buf = {k: [] for k in self.teams}, {k: [] for k in self.teams}, []
        done_buf, trunc_buf, term_buf, outcomes, decides, acts, ended_envs = [], [], {}, [], [], [], []
        group = f"stage {self.stage}"
        for _ in range(T):
            if clocked:
                clock_buf.append(self.env.episode_clock())  # the clock of obs: read before the step
            if self.holds:
                decides.append(self.env.wind.decides())  # whether the wind's action this step is new
                acts.append(self.wind_acts())  # whether it counts (none where the stage has no wind)
            actions = self.act(actor_inputs(obs, self.cfg.drone_sees_ee_velocity, self.members),
                               acts=acts[-1] if self.holds else None)
            next_obs, rewards, terminated, truncated, info = self.env.step(actions)
            self.exposure.record(group, info)
            for k, v in obs.items():
                obs_buf[k].append(v)
            for a in agents:
                act_buf[a].append(actions[a])
            if truncated.any() and bootstrapping:
                final = critic_obs(info["final_obs"], info["final_clock"] if clocked else None, self.members)
                for k in self.teams:
                    final_cobs[k].append(final[k][truncated])
            for k in self.teams:
                rew_buf[k].append(rewards[k])
            done_buf.append(terminated | truncated)
            trunc_buf.append(truncated)
            for name, v in info["reward_terms"].items():
                term_buf.setdefault(name, []).append(v)
            ended = np.flatnonzero(info["success"] | info["crash"] | info["timeout"])
            outcomes += [(int(info["success"][i]), int(info["crash"][i]), int(info["timeout"][i]),
                          int(info["crash_cause"][i])) for i in ended]
            ended_envs.append(ended)
            obs = next_obs
        stacked = {k: np.array(v) for k, v in obs_buf.items()}  # (T, N, obs)
        inputs = actor_inputs(stacked, self.cfg.drone_sees_ee_velocity, self.members)
        cobs = critic_obs(stacked, np.array(clock_buf) if clocked else None, self.members)
        last = critic_obs(obs, self.env.episode_clock() if clocked else None, self.members)
        batch = {"obs": {a: inputs[a] for a in agents},
                 "act": {a: np.array(v) for a, v in act_buf.items()},
                 "critic_obs": {k: cobs[k] for k in self.teams},
                 "reward": {k: np.array(v) for k, v in rew_buf.items()},
                 "last_critic_obs": last,
                 "final_critic_obs": {k: np.concatenate(v) if v else np.zeros((0, last[k].shape[1]))
                                      for k, v in final_cobs.items()},
                 "done": np.array(done_buf, dtype=np.float32), "truncated": np.array(trunc_buf),
                 "decides": np.array(decides), "last_decides": self.env.wind.decides() if self.holds else None,
                 "acts": np.array(acts),
                 "logp": {}, "value": {}, "next_value": {}, "team_reward": {}, "team_done": {}, "learn": {},
                 "terms": mean_terms(term_buf, T), "ended_env": np.concatenate(ended_envs)}  # (E,) as outcomes
        self.evaluate(batch)
        return batch, outcomes, obs

    def update(self, batch):
        """GAE per team, then a HAPPO update per team (on ``update_threads`` torch threads);
        returns the loss logs."""
        torch.set_num_threads(self.cfg.update_threads)
        try:
            return self._update(batch)
        finally:
            torch.set_num_threads(self.cfg.torch_threads)

    def _update(self, batch):
        logs = {}
        flat = lambda x: torch.as_tensor(x.reshape(-1, *x.shape[2:]), dtype=torch.float32)  # noqa: E731
        stage = get_stage(self.stage)
        # Stage 0 trains the drone alone (Sec. 3.4). Implementation detail: the wind agent
        # learns only where its wind blows (stages 2-3, Table 1); before that its actions
        # have no effect and an update would only spend CPU.
        trainable = {"drone"} if stage.arm_frozen else None
        for k, team in self.teams.items():
            if (k == "B" and not stage.adversary) or k in self.frozen:
                continue
            learn = batch["learn"].get(k)  # None: every step is a sample; else the team's decisions
            if learn is not None and learn.sum() < 2:  # no advantage to normalise (short rollouts)
                continue
            reward, done = (batch["reward"][k], batch["done"]) if learn is None else (batch["team_reward"][k],
                                                                                     batch["team_done"][k])
            adv, ret = gae(reward, batch["value"][k], batch["next_value"][k], done, team.cfg.gamma, team.cfg.lam, learn)
            pick = flat if learn is None else lambda x: torch.as_tensor(x[learn], dtype=torch.float32)  # noqa: E731
            team_batch = {"obs": {a: pick(batch["obs"][a]) for a in team.actors},
                          "act": {a: pick(batch["act"][a]) for a in team.actors},
                          "logp": {a: pick(batch["logp"][a]) for a in team.actors},
                          "critic_obs": pick(batch["critic_obs"][k]), "adv": pick(adv),
                          "ret": pick(ret), "v_old": pick(batch["value"][k])}
            for name, v in happo_update(team, team_batch, self.gen, trainable).items():
                logs[f"{name}_{k}" if name == "value_loss" else name] = v
            for a, actor in team.actors.items():  # normalisers see the batch after the update
                actor.obs_norm.update(team_batch["obs"][a])
            team.critic.obs_norm.update(team_batch["critic_obs"])
        return logs

    def iterate(self, obs):
        """One iteration: rollout, update, counters; returns (batch, outcomes, logs, next obs)."""
        batch, outcomes, obs = self.rollout(obs)
        logs = self.update(batch)
        self.search_log = self.search_step(batch, outcomes)
        self.iteration += 1
        self.env_step += self.cfg.steps_per_iter
        self.window.extend(outcomes)
        return batch, outcomes, logs, obs

    def search_step(self, batch, outcomes):
        """The wind population's search (``search.MemberSearch``) after an iteration of a stage
        with an adversary: tally its episodes by member, and exploit / explore when due. Returns
        progress.csv's search columns (empty between checks)."""
        if self.search is None or not get_stage(self.stage).adversary or "B" in self.frozen:
            return {}
        self.search.record(batch["ended_env"], [o[0] for o in outcomes])
        rates = self.search.rates()
        move = self.search.step(self.teams["B"].actors["wind"], self.teams["B"].actor_opts["wind"])
        if self.search.iterations:  # not a check
            return {}
        return {"member_success": " ".join(f"{r:.3f}" for r in rates),
                "search_move": "" if move is None else f"{move['weakest']}<-{move['hardest']} mirror {'xyz'[move['axis']]}"}

    def advance_curriculum(self, outcomes):
        """Feed finished episodes to the stage curriculum; adapt sigma (the bidirectional rule); switch stage.

        Returns the stage changes and, after a change (which resets every env), the new obs.
        """
        if self.curriculum is None:
            return [], None
        before = len(self.curriculum.history)
        changes = self.curriculum.record(np.array([o[0] for o in outcomes], dtype=bool), self.env_step)
        stage_cfg = get_stage(self.stage)
        for batch in self.curriculum.history[before:] if stage_cfg.adversary else ():
            if batch["stage"] != self.stage:
                continue
            if self.bidirectional:
                self.sigma = sigma_update(self.sigma, 1.0 - batch["success_rate"],
                                          stage_cfg.sigma_min, stage_cfg.sigma_max * self.cfg.sigma_cap_scale)
            if self.moves_authority:
                self.authority = authority_update(self.authority, 1.0 - batch["success_rate"])
        self.env.sigma = self.sigma
        if self.curriculum.stage != self.stage:
            self.stage = self.curriculum.stage
            self.sigma = get_stage(self.stage).sigma
            self.authority = 0.0 if self.moves_authority else 1.0  # each stage starts at the default model
            self.exposure.new_episodes()
            self.env.wind.constants = wind_constants(self.cfg, self.authority)
            return changes, self.env.set_stage(self.stage, self.sigma)
        self.env.wind.constants = wind_constants(self.cfg, self.authority)
        return changes, None

    # ------------------------------------------------------------- checkpoints
    def state_dict(self):
        return {"teams": {k: t.state_dict() for k, t in self.teams.items()},
                "curriculum": None if self.curriculum is None else self.curriculum.state_dict(),
                "stage": self.stage, "sigma": self.sigma, "authority": self.authority, "iteration": self.iteration,
                "env_step": self.env_step, "window": [list(o) for o in self.window],
                "torch_rng": torch.get_rng_state(), "gen": self.gen.get_state(),
                "env_rng": json.dumps(self.env.rng.bit_generator.state), "exposure": self.exposure.state_dict(),
                **({"search": self.search.state_dict()} if self.search else {})}

    def load_state_dict(self, state):
        for k, team in self.teams.items():
            team.load_state_dict(state["teams"][k])
        if self.curriculum is not None:
            self.curriculum.load_state_dict(state["curriculum"])
        self.stage, self.sigma = state["stage"], state["sigma"]
        self.authority = float(state.get("authority", self.authority))  # a checkpoint older than the key: the start's
        self.env.wind.constants = wind_constants(self.cfg, self.authority)
        self.iteration, self.env_step = state["iteration"], state["env_step"]
        self.window = deque((tuple(o) for o in state["window"]), maxlen=WINDOW_EPISODES)  # (s, c, t, cause)
        torch.set_rng_state(state["torch_rng"])
        self.gen.set_state(state["gen"])
        self.env.rng.bit_generator.state = json.loads(state["env_rng"])
        self.exposure.load_state_dict(state["exposure"])
        if self.search and "search" in state:
            self.search.load_state_dict(state["search"])

    def save(self, name, policy_only=False):
        """Write a checkpoint (atomically) and exposure.csv; ``policy_only``: without the
        optimisers' state (``runs.policy_only``), for a finished run or a stage's entry."""
        state = self.state_dict()
        path = runs.save_checkpoint(runs.policy_only(state) if policy_only else state,
                                    os.path.join(self.cfg.out, name))
        self.exposure.write_csv(os.path.join(self.cfg.out, "exposure.csv"))
        return path

    def save_snapshot(self):
        """The actors as they are now (``runs.actors_only``): snapshot_step<n>.pt."""
        path = os.path.join(self.cfg.out, f"snapshot_step{self.env_step}.pt")
        return runs.save_checkpoint(runs.actors_only(self.state_dict()), path)

    def resume_from(self, path):
        """Restore from a run's checkpoint; one that does not fit is a one-line error."""
        state = runs.load_checkpoint(path)
        if "exposure" not in state:  # written before the exposure histograms existed
            print(f"{path} has no exposure histograms (an older checkpoint): they restart empty", file=sys.stderr)
            state["exposure"] = Exposure(ce.CONTROL_DT_S).state_dict()
        load_fitting(lambda: self.load_state_dict(state), path)
        if state.get(runs.POLICY_ONLY):
            # Implementation detail: a finished run keeps no optimiser state (runs.py), so a run
            # trained further than its first budget starts Adam's moments afresh.
            print(f"{path} is a finished run's policy-only checkpoint: training goes on from its "
                  "networks, with the optimisers' state restarted", file=sys.stderr)
