"""The catch task (Sec. 3.1, Appendix D) as a TorchRL environment of N scenes stepped together.

``CatchTorchEnv(num_envs=64, ...)`` is an ``EnvBase`` with ``batch_size=[num_envs]`` over one
``catch_env.CatchEnv``, which keeps every rule of the task (``task.py``, ``rewards.py``); this
module only translates between the kit's batched dialect (dicts of (N, d) float64 arrays,
auto-reset) and TorchRL's tensordicts, in the layout TorchRL's MARL tools read (its VMAS and
PettingZoo wrappers, BenchMARL): each group a sub-tensordict of batch (N, agents).

One group per agent, ``drone``, ``arm`` and, for HARL-AC, ``wind``: the agents are
heterogeneous (observations of 23 / 37 / 19, actions of 4 / 6 / 3), so they do not stack into
one group's tensors, and the kit shares no parameters between them (each has its own actor,
``networks.py``), which is what a group of one agent says to TorchRL's MARL tools. The DR and
Baseline SS4 winds (Sec. 4.1, 5.2) are stochastic, with no agent and no ``wind`` group.

| paper (Sec. 3.1, App. D)                 | key (after ``next`` in a step's output)     | shape    |
|------------------------------------------|----------------------------------------------|----------|
| agent g's observation, action            | ``(g, "observation")``, ``(g, "action")``   | (N, 1, d) |
| r_A (drone, arm), r_B (wind)             | ``(g, "reward")``                           | (N, 1, 1) |
| success, crash / the 250-step time-out   | ``terminated`` / ``truncated``, ``done``    | (N, 1)   |
| Team A's critic input (drone ++ arm ++ clock) | ``state``                              | (N, 62)  |
| Team B's critic input (wind ++ clock)    | ``("wind", "state")``                       | (N, 1, 21) |
| the step's outcome                       | ``("info", k)``, k in ``OUTCOMES``: bool     | (N, 1)   |
| the crash's cause (``CRASH_CAUSES``)     | ``("info", "crash_cause")``: int64          | (N, 1)   |
| the wind's next action counts            | ``("info", "wind_decides")``: bool (HARL-AC) | (N, 1)   |

The team states are what the kit's critics read (``config.critic_obs`` with
``CatchEnv.episode_clock``), as ``pettingzoo_env.team_state`` gives them. The outcome flags
are the step's (all False at a reset and while an episode runs); ``wind_decides`` is
``CatchEnv.wind.decides()``: in a frame's root it says whether the action taken there counts
(the wind holds each action ``wind_decision_steps`` steps and ignores the others); it is True
at an episode's first step, and so in the ``next`` of a step that ended an episode.

Resets: ``CatchEnv`` resets each env on its own when its episode ends, inside its ``step``.
Here a step's ``next`` keeps what the ended episode's last step gave (``info["final_obs"]``,
``info["final_clock"]``), and ``done`` asks TorchRL for a reset; ``_reset`` with the
``"_reset"`` mask then hands over the first observation of the episode ``CatchEnv`` already
began, so the random stream is the one ``CatchEnv`` alone draws. A mask that names an env whose
episode runs starts a new one there (dropped without an outcome, as ``CatchEnv.set_stage``
drops episodes); a reset without a mask resets every env (``CatchEnv.reset``).

An action outside [-1, 1] is clipped, as ``CatchEnv`` does (DESIGN 12); an action of the wrong
shape, a non-finite one and a missing group are one-line errors naming the group. The wind's
action where it does not decide is ignored, as is the arm's in stage 0.
"""

import numbers

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

import catch_env as ce
from config import BASELINE_SIGMA, BASELINE_STAGE, TrainConfig, critic_dims, critic_obs
from curriculum import NUM_STAGES

OBS_DIMS = {"drone": ce.DRONE_OBS_DIM, "arm": ce.ARM_OBS_DIM, "wind": ce.WIND_OBS_DIM}
TEAM = {"drone": "A", "arm": "A", "wind": "B"}
OUTCOMES = ("success", "crash", "timeout", "nonfinite")  # bool entries of ("info", k)
CRASH_CAUSES = ce.CRASH_CAUSES  # ("info", "crash_cause") indexes it
# Implementation detail: observations, states, actions and rewards are float32, the dtype of
# TorchRL's networks; CatchEnv computes in float64 and each value is cast once.
DTYPE = torch.float32


class CatchTorchEnv(EnvBase):
    """N scenes of the catch task as a TorchRL ``EnvBase`` (module docstring)."""

    def __init__(self, method="harl-ac", stage=NUM_STAGES - 1, sigma=None, seed=0,
                 wind_decision_steps=TrainConfig.wind_decision_steps, num_envs=64):
        """``method``: harl-ac (the wind is an agent), dr or baseline-ss4 (a stochastic wind);
        ``stage``: the curriculum stage of Table 1 (default 3, the full task); ``sigma``: the
        Dryden intensity (default the stage's; baseline-ss4 plays stage 3 at sigma 4 only);
        ``seed``: of CatchEnv's random stream (``set_seed`` restarts it); ``wind_decision_steps``:
        how often the wind agent acts (harl-ac; default the training runs' 25); ``num_envs``: N."""
        baseline = ((BASELINE_STAGE, None), (BASELINE_STAGE, BASELINE_SIGMA))  # DESIGN 7: its one condition
        if method == "baseline-ss4" and (stage, sigma) not in baseline:
            raise ValueError(f"method 'baseline-ss4' plays stage {BASELINE_STAGE} at sigma {BASELINE_SIGMA} "
                             f"(DESIGN 7); got stage {stage}, sigma {sigma}: use method='dr' for another.")
        sigma = BASELINE_SIGMA if method == "baseline-ss4" else sigma
        if sigma is not None and not (isinstance(sigma, numbers.Real) and np.isfinite(sigma) and sigma >= 0):
            raise ValueError(f"sigma must be a finite Dryden intensity >= 0 (m/s) or None; got {sigma!r}.")
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive int; got {num_envs!r}.")
        super().__init__(batch_size=torch.Size([num_envs]))
        self._env = ce.CatchEnv(num_envs, stage=stage, method=method, seed=seed, sigma=sigma,
                                wind_decision_steps=wind_decision_steps)
        self.method, self.stage, self.sigma, self.num_envs = method, stage, self._env.sigma, num_envs
        self.groups = ("drone", "arm") + (("wind",) if method == "harl-ac" else ())
        self.group_map = {g: [g] for g in self.groups}
        # CatchEnv's observations now (after its auto-reset) and the envs whose episode ended at the
        # last step, in a dict: an attribute of the env is set through torch.nn.Module's setter
        self._now = {"obs": None, "ended": np.zeros(num_envs, dtype=bool)}
        self._make_specs()

    # ----------------------------------------------------------------- specs
    def _make_specs(self):
        n, dims = self.num_envs, critic_dims(critic_sees_clock=True)
        flag = lambda: Categorical(2, (n, 1), dtype=torch.bool)  # noqa: E731
        self.full_observation_spec = Composite(
            {g: Composite(observation=Unbounded((n, 1, OBS_DIMS[g]), dtype=DTYPE), shape=(n, 1)) for g in self.groups},
            state=Unbounded((n, dims["A"]), dtype=DTYPE),
            info=Composite({k: flag() for k in OUTCOMES + self._decides_key()},
                           crash_cause=Categorical(len(CRASH_CAUSES), (n, 1), dtype=torch.int64), shape=(n,)),
            shape=(n,))
        if "wind" in self.groups:
            self.full_observation_spec["wind", "state"] = Unbounded((n, 1, dims["B"]), dtype=DTYPE)
        self.full_action_spec = Composite(
            {g: Composite(action=Bounded(-1.0, 1.0, (n, 1, ce.ACT_DIMS[g]), dtype=DTYPE), shape=(n, 1))
             for g in self.groups}, shape=(n,))
        self.full_reward_spec = Composite(
            {g: Composite(reward=Unbounded((n, 1, 1), dtype=DTYPE), shape=(n, 1)) for g in self.groups}, shape=(n,))
        self.full_done_spec = Composite(done=flag(), terminated=flag(), truncated=flag(), shape=(n,))

    def _decides_key(self):
        return ("wind_decides",) if "wind" in self.groups else ()

    # ----------------------------------------------------------------- EnvBase
    def _set_seed(self, seed):
        self._env.rng = np.random.default_rng(seed)  # every draw of an episode comes from it

    def _reset(self, tensordict=None, **kwargs):
        mask = None if tensordict is None else tensordict.get("_reset", None)
        now = self._now
        if mask is None or now["obs"] is None:
            now["obs"] = self._env.reset()
        else:
            running = np.flatnonzero(mask.reshape(-1).numpy() & ~now["ended"])
            if len(running):
                # Implementation detail: CatchEnv has no public reset of some envs; this is the
                # one its step applies at an episode's end
                self._env._reset_envs(running)
                now["obs"] = self._env._observe()
        now["ended"] = np.zeros(self.num_envs, dtype=bool)
        return self._frame(now["obs"], self._env.episode_clock())

    def maybe_reset(self, tensordict):
        """``EnvBase.maybe_reset`` (what ``rollout`` and the collectors call after each step):
        where ``tensordict`` (a step's ``next``, moved to the root) is done, the first frame of
        the next episode. ``_reset`` gets the ``"_reset"`` mask and gives every env's frame, the
        others' as ``tensordict`` holds them (the env's state there has not changed), so one
        ``update`` is the merge. Implementation detail: TorchRL's own merge (a masked ``where``
        over every entry, with its checks; the same frames, a test shows) cost 0.2 ms more a
        step of 64 scenes, 3.3 against 3.1 ms of CPU time, with random actions in stage 0,
        where some env ends at most steps (CatchEnv.step alone: 2.1 ms)."""
        done = tensordict.get("done", None)
        if done is None or not done.any():
            return tensordict
        return tensordict.update(self._reset(TensorDict({"_reset": done.clone()}, batch_size=self.batch_size)))

    def _step(self, tensordict):
        obs, rewards, terminated, truncated, info = self._env.step(self._actions(tensordict))
        self._now.update(obs=obs, ended=terminated | truncated)
        # info["final_obs"] is every env's observation before CatchEnv's auto-reset: the last
        # step of an ended episode, the running step of the others
        return self._frame(info["final_obs"], info["final_clock"], (rewards, terminated, truncated, info))

    def _frame(self, obs, clock, step=None):
        """The module docstring's entries of observations ``obs`` at ``clock``: a reset's, or
        with ``step`` (CatchEnv.step's rewards, terminated, truncated and info) a step's ``next``.
        Implementation detail: built with TensorDict's unchecked constructor (about a third of
        the frame's cost); check_env_specs in the tests holds every shape to the specs."""
        n, new = self.num_envs, TensorDict._new_unsafe
        as_tensor = lambda x, *shape: torch.from_numpy(x.astype(np.float32).reshape(n, *shape))  # noqa: E731
        as_flag = lambda x: torch.from_numpy(x.reshape(n, 1))  # noqa: E731
        states = critic_obs(obs, clock)
        if step is None:
            info = {k: torch.zeros((n, 1), dtype=torch.bool) for k in OUTCOMES}
            info["crash_cause"] = torch.zeros((n, 1), dtype=torch.int64)
            ends = [torch.zeros((n, 1), dtype=torch.bool) for _ in range(3)]
        else:
            rewards, terminated, truncated, step_info = step
            reward = {k: as_tensor(rewards[k], 1, 1) for k in {TEAM[g] for g in self.groups}}
            info = {k: as_flag(step_info[k]) for k in OUTCOMES + ("crash_cause",)}
            ends = [as_flag(terminated | truncated), as_flag(terminated), as_flag(truncated)]
        if "wind" in self.groups:
            info["wind_decides"] = as_flag(self._env.wind.decides())
        groups = {}
        for g in self.groups:
            entries = {"observation": as_tensor(obs[g], 1, -1)}
            if step is not None:
                entries["reward"] = reward[TEAM[g]]
            if g == "wind":
                entries["state"] = as_tensor(states["B"], 1, -1)
            groups[g] = new(entries, batch_size=torch.Size((n, 1)))
        return new({**groups, "state": as_tensor(states["A"], -1), "info": new(info, batch_size=self.batch_size),
                    **dict(zip(("done", "terminated", "truncated"), ends))}, batch_size=self.batch_size)

    def _actions(self, tensordict):
        """Each group's action as CatchEnv's (N, d) array, after the checks (module docstring)."""
        out = {}
        for g in self.groups:
            a = tensordict.get((g, "action"), None)
            expected = (self.num_envs, 1, ce.ACT_DIMS[g])
            if a is None:
                raise KeyError(f"the tensordict has no ({g!r}, 'action') entry: every group acts at each step "
                               f"({', '.join(self.groups)}).")
            if tuple(a.shape) != expected:
                raise ValueError(f"the action of group {g!r} has shape {tuple(a.shape)}; expected {expected}.")
            a = a.detach().cpu().numpy().reshape(self.num_envs, -1)  # the env's device is the CPU
            if not np.isfinite(a).all():
                raise ValueError(f"the action of group {g!r} is not finite in env(s) "
                                 f"{np.flatnonzero(~np.isfinite(a).all(1)).tolist()}.")
            out[g] = a
        return out

    def close(self, *, raise_if_closed=True):
        self._env.close()
        super().close(raise_if_closed=raise_if_closed)
