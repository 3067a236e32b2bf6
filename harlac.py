"""HARL-AC teaching kit: training (Sec. 3.4-3.5, 4.1-4.2, Appendix B) and the command line.

``python harlac.py train`` trains Team A (drone + arm) with HAPPO against the learned wind
(Team B) under the 4-stage curriculum and the bidirectional sigma curriculum (method
``harl-ac``); ``--method dr`` replaces the wind agent by the stochastic two-process Dryden
wind with sigma fixed per stage (Sec. 4.1); ``--method baseline-ss4`` trains with no
curriculum in the sea-state-4 conditions (DESIGN 7). A run folder holds ``config.json``,
``progress.csv``, ``transitions.csv`` and checkpoints; ``--resume DIR`` continues a run.

One iteration: ``rollout_steps`` control steps of all ``num_envs`` envs (sampled actions),
GAE per team, one HAPPO update per team (stage 0: the drone alone), the feature normalisers
see the batch, then the finished episodes go to the stage curriculum (batches of 512).
"""

import argparse
import csv
import dataclasses
import json
import os
import signal
import sys
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np
import torch

import catch_env as ce
from exposure import Exposure
from curriculum import StageCurriculum, get_stage, sigma_update
from happo import HAPPOConfig, Team, config_from_json, gae, happo_update, load_fitting


@dataclass
class TrainConfig:
    """Everything that defines a training run; saved as the run's config.json."""

    method: str = "harl-ac"  # harl-ac | dr | baseline-ss4
    seed: int = 0  # seeds the envs, torch and the update order
    total_steps: int = 20_000_000  # env steps (all envs together) to train for
    num_envs: int = 64  # scenes stepped together in one PyBullet client
    rollout_steps: int = 128  # control steps per env per iteration (T)
    out: str = ""  # run folder; default runs/<method>-seed<seed>
    torch_threads: int = 1  # one core steps PyBullet; torch is small at this batch
    checkpoint_every: int = 25  # iterations between rolling checkpoints
    # Implementation detail, off by default (DESIGN 3 keeps the paper's 23-D drone obs): the
    # drone's actor also reads the end effector's linear velocity from the arm's obs, so it
    # can follow a goal the waves move (see ``actor_inputs``).
    drone_sees_ee_velocity: bool = False
    # Implementation detail, on by default (Sec. 3.1 gives the critics the 60-D and 19-D
    # obs; ``--no-critic-sees-clock`` restores them): both critics also read the episode
    # clock (elapsed time and the capture hold counter, ``CatchEnv.episode_clock``), on which
    # the return depends but no obs holds. Without it, stage 3 trained at sigma about 4.5 and
    # ended under 80 % success; with it, at sigma's cap of 7 (see ``critic_obs``, README).
    # The actors, and so the policies as deployed, are the paper's either way.
    critic_sees_clock: bool = True
    happo: HAPPOConfig = field(default_factory=HAPPOConfig)

    def __post_init__(self):
        if self.method not in ce.METHODS:
            raise ValueError(f"--method must be one of {', '.join(ce.METHODS)}; got {self.method!r}.")
        for name in ("total_steps", "num_envs", "rollout_steps", "torch_threads", "checkpoint_every"):
            if getattr(self, name) < 1:
                raise ValueError(f"--{name.replace('_', '-')} must be a positive integer.")
        if isinstance(self.happo, dict):
            self.happo = config_from_json(self.happo)
        if not self.out:
            self.out = os.path.join("runs", f"{self.method}-seed{self.seed}")

    @property
    def steps_per_iter(self):
        return self.num_envs * self.rollout_steps


def train_config_from_json(d):
    """A run's config.json as a TrainConfig, as ``--resume``, ``eval`` and ``reproduce`` read it.

    A key that an older run's file lacks takes the meaning it had when that run was trained,
    which is not always today's default: runs without ``critic_sees_clock`` had the paper's
    critics.
    """
    return TrainConfig(**{"critic_sees_clock": False, **d})


HELP = {
    "method": "harl-ac (learned wind adversary + bidirectional sigma), dr (stochastic wind, "
              "sigma fixed per stage) or baseline-ss4 (no curriculum, sea state 4)",
    "seed": "random seed of the envs, torch and the HAPPO agent order",
    "total_steps": "env steps to train for, all envs together",
    "num_envs": "number of scenes simulated together",
    "rollout_steps": "control steps per env per iteration; a batch is num_envs x rollout_steps",
    "out": "run folder (default runs/<method>-seed<seed>)",
    "torch_threads": "torch CPU threads",
    "checkpoint_every": "iterations between rolling checkpoints",
    "drone_sees_ee_velocity": "an experiment, not the paper's layout: the drone's actor also reads "
                              "the end effector's linear velocity (26-D input instead of 23-D)",
    "critic_sees_clock": "both team critics also read the episode's elapsed time and capture hold "
                         "counter (62-D and 21-D inputs); --no-critic-sees-clock gives the paper's "
                         "60-D and 19-D critics",
}

EE_VEL_DIM = ce.ARM_OBS["ee_lin_vel"].stop - ce.ARM_OBS["ee_lin_vel"].start


def team_a_agents(drone_sees_ee_velocity=False):
    """Team A's actors as name -> (input size, action size)."""
    drone_in = ce.DRONE_OBS_DIM + (EE_VEL_DIM if drone_sees_ee_velocity else 0)
    return {"drone": (drone_in, ce.DRONE_ACT_DIM), "arm": (ce.ARM_OBS_DIM, ce.ARM_ACT_DIM)}


def actor_inputs(obs, drone_sees_ee_velocity=False):
    """What each actor reads: its own obs (DESIGN 3), or, with ``drone_sees_ee_velocity``,
    the drone's 23-D obs followed by the arm's observed end-effector velocity (3).

    Why the option exists: in stage 3 the waves move the goal (heave std 0.37 m at sigma 7),
    and a memoryless actor that sees only the goal's position cannot lead it. The scripted
    controller goes from 36 % to 84 % success at sigma 7 with waves when it tracks the goal's
    velocity (results/experiments/goal-velocity). The critics are unchanged: Team A's already
    sees the arm's obs.
    """
    if not drone_sees_ee_velocity:
        return obs
    drone = np.concatenate([obs["drone"], obs["arm"][:, ce.ARM_OBS["ee_lin_vel"]]], axis=1)
    return {**obs, "drone": drone}


TEAM_B_AGENTS = {"wind": (ce.WIND_OBS_DIM, ce.WIND_ACT_DIM)}
BASELINE_STAGE, BASELINE_SIGMA = 3, 4.0  # DESIGN 7: sea state 4 = sigma 4 DR wind with waves
WINDOW_EPISODES = 512  # outcome rates in the log: the last 512 finished episodes


CLOCK_DIM = 2  # CatchEnv.episode_clock: elapsed steps / 250, hold counter / 150


def critic_dims(critic_sees_clock=False):
    """Input sizes of the team critics: 60 and 19 (Sec. 3.1), each + 2 with the clock."""
    extra = CLOCK_DIM if critic_sees_clock else 0
    return {"A": ce.DRONE_OBS_DIM + ce.ARM_OBS_DIM + extra, "B": ce.WIND_OBS_DIM + extra}


def critic_obs(obs, clock=None):
    """Sec. 3.1: Team A's critic sees drone ++ arm (60-D); Team B's the wind obs (19-D).

    With ``clock`` ((N, 2), ``CatchEnv.episode_clock``) both also see the episode clock.
    Why the option exists: a catch pays the magnet bonus after 150 consecutive steps in the
    sphere, so the value of a state inside it depends on how long the hold has lasted (0.99^150
    = 0.22 of the bonus at its start, 0.99 at its end) and on the time left, and neither is in
    any obs. Without them the critic averages over holds, and a step that breaks a long hold
    looks little worse than one that breaks a short one. In the seed-0 runs every timed-out
    episode had been inside the sphere and broken its hold (results/experiments/timeouts).
    """
    out = {"A": np.concatenate([obs["drone"], obs["arm"]], axis=1), "B": obs["wind"]}
    if clock is None:
        return out
    return {k: np.concatenate([v, clock], axis=1) for k, v in out.items()}


class Trainer:
    """Holds the envs, the teams, the curricula and the run folder of one training run."""

    def __init__(self, cfg):
        self.cfg = cfg
        torch.manual_seed(cfg.seed)
        torch.set_num_threads(cfg.torch_threads)
        self.gen = torch.Generator().manual_seed(cfg.seed)
        self.adversarial = cfg.method == "harl-ac"
        team_a = team_a_agents(cfg.drone_sees_ee_velocity)
        dims = critic_dims(cfg.critic_sees_clock)
        self.teams = {"A": Team("A", team_a, dims["A"], cfg.happo)}
        if self.adversarial:
            self.teams["B"] = Team("B", TEAM_B_AGENTS, dims["B"], cfg.happo)
        self.curriculum = None if cfg.method == "baseline-ss4" else StageCurriculum()
        self.stage = BASELINE_STAGE if self.curriculum is None else self.curriculum.stage
        self.sigma = BASELINE_SIGMA if self.curriculum is None else get_stage(self.stage).sigma
        self.env = ce.CatchEnv(cfg.num_envs, stage=self.stage, method=cfg.method, seed=cfg.seed,
                               sigma=self.sigma)
        self.iteration, self.env_step = 0, 0
        self.window = deque(maxlen=WINDOW_EPISODES)
        self.exposure = Exposure(ce.CONTROL_DT_S)  # Sec. 5.1: what Team A was exposed to, per stage
        self.stopped = False  # set by train(): True if a Ctrl-C ended the run before its budget

    # ------------------------------------------------------------- acting
    @torch.no_grad()
    def act(self, obs, deterministic=False):
        """Every agent's action for a dict of (N, obs) arrays: sampled, or the mean."""
        actions = {}
        for team in self.teams.values():
            for name, actor in team.actors.items():
                actions[name] = actor.act(torch.as_tensor(obs[name], dtype=torch.float32), deterministic)[0].numpy()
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
        for team in self.teams.values():
            for name, actor in team.actors.items():
                logp = actor.log_prob(flat(batch["obs"][name]), flat(batch["act"][name]))
                batch["logp"][name] = logp.numpy().reshape(shape)
        for k, team in self.teams.items():
            batch["value"][k] = team.critic.value(flat(batch["critic_obs"][k])).numpy().reshape(shape)
            last = team.critic.value(flat(batch["last_critic_obs"][k])).numpy()
            boot = np.zeros(shape, dtype=np.float32)
            t_idx, n_idx = np.nonzero(batch["truncated"])
            if len(t_idx):  # bootstrap at a time-out from the episode's last observation (DESIGN 4)
                boot[t_idx, n_idx] = team.critic.value(flat(batch["final_critic_obs"][k])).numpy()
            following = np.concatenate([batch["value"][k][1:], last[None]], axis=0)  # V(s_{t+1})
            batch["next_value"][k] = np.where(batch["done"] > 0, boot, following)

    # ------------------------------------------------------------- one iteration
    def rollout(self, obs):
        """T control steps of every env; returns the batch (numpy, (T, N, ...)), outcomes, obs."""
        T = self.cfg.rollout_steps
        agents = [a for t in self.teams.values() for a in t.actors]
        obs_buf, act_buf = {a: [] for a in agents}, {a: [] for a in agents}
        cobs_buf, rew_buf = {k: [] for k in self.teams}, {k: [] for k in self.teams}
        final_cobs = {k: [] for k in self.teams}
        done_buf, trunc_buf, terms, outcomes = [], [], {}, []
        clock = self.env.episode_clock if self.cfg.critic_sees_clock else lambda: None
        for _ in range(T):
            inputs = actor_inputs(obs, self.cfg.drone_sees_ee_velocity)
            c = critic_obs(obs, clock())  # the clock of obs: read before the step
            actions = self.act(inputs)
            next_obs, rewards, terminated, truncated, info = self.env.step(actions)
            self.exposure.record(f"stage {self.stage}", info)
            for a in agents:
                obs_buf[a].append(inputs[a])
                act_buf[a].append(actions[a])
            if truncated.any():
                final = critic_obs(info["final_obs"], info["final_clock"] if self.cfg.critic_sees_clock else None)
            for k in self.teams:
                cobs_buf[k].append(c[k])
                rew_buf[k].append(rewards[k])
                if truncated.any():
                    final_cobs[k].append(final[k][truncated])
            done_buf.append(terminated | truncated)
            trunc_buf.append(truncated)
            for name, v in info["reward_terms"].items():
                terms[name] = terms.get(name, 0.0) + float(v.mean())
            ended = np.flatnonzero(info["success"] | info["crash"] | info["timeout"])
            outcomes += [(int(info["success"][i]), int(info["crash"][i]), int(info["timeout"][i]),
                          int(info["crash_cause"][i])) for i in ended]
            obs = next_obs
        last = critic_obs(obs, clock())
        batch = {"obs": {a: np.array(v) for a, v in obs_buf.items()},
                 "act": {a: np.array(v) for a, v in act_buf.items()},
                 "critic_obs": {k: np.array(v) for k, v in cobs_buf.items()},
                 "reward": {k: np.array(v) for k, v in rew_buf.items()},
                 "last_critic_obs": last,
                 "final_critic_obs": {k: np.concatenate(v) if v else np.zeros((0, last[k].shape[1]))
                                      for k, v in final_cobs.items()},
                 "done": np.array(done_buf, dtype=np.float32), "truncated": np.array(trunc_buf),
                 "logp": {}, "value": {}, "next_value": {}, "terms": {k: v / T for k, v in terms.items()}}
        self.evaluate(batch)
        return batch, outcomes, obs

    def update(self, batch):
        """GAE per team, then a HAPPO update per team; returns the loss logs."""
        cfg, logs = self.cfg.happo, {}
        flat = lambda x: torch.as_tensor(x.reshape(-1, *x.shape[2:]), dtype=torch.float32)  # noqa: E731
        stage = get_stage(self.stage)
        # Stage 0 trains the drone alone (Sec. 3.4). Implementation detail: the wind agent
        # learns only where its wind blows (stages 2-3, Table 1); before that its actions
        # have no effect and an update would only spend CPU.
        trainable = {"drone"} if stage.arm_frozen else None
        for k, team in self.teams.items():
            if k == "B" and not stage.adversary:
                continue
            adv, ret = gae(batch["reward"][k], batch["value"][k], batch["next_value"][k], batch["done"],
                           cfg.gamma, cfg.lam)
            team_batch = {"obs": {a: flat(batch["obs"][a]) for a in team.actors},
                          "act": {a: flat(batch["act"][a]) for a in team.actors},
                          "logp": {a: flat(batch["logp"][a]) for a in team.actors},
                          "critic_obs": flat(batch["critic_obs"][k]), "adv": flat(adv),
                          "ret": flat(ret), "v_old": flat(batch["value"][k])}
            for name, v in happo_update(team, team_batch, self.gen, trainable).items():
                logs[f"{name}_{k}" if name == "value_loss" else name] = v
            for a, actor in team.actors.items():  # normalisers see the batch after the update
                actor.obs_norm.update(team_batch["obs"][a])
            team.critic.obs_norm.update(team_batch["critic_obs"])
        return logs

    def advance_curriculum(self, outcomes):
        """Feed finished episodes to the stage curriculum; adapt sigma (harl-ac); switch stage.

        Returns the stage changes and, after a change (which resets every env), the new obs.
        """
        if self.curriculum is None:
            return [], None
        before = len(self.curriculum.history)
        changes = self.curriculum.record(np.array([o[0] for o in outcomes], dtype=bool), self.env_step)
        stage_cfg = get_stage(self.stage)
        if self.adversarial and stage_cfg.adversary:
            for batch in self.curriculum.history[before:]:
                if batch["stage"] == self.stage:
                    self.sigma = sigma_update(self.sigma, 1.0 - batch["success_rate"],
                                              stage_cfg.sigma_min, stage_cfg.sigma_max)
        self.env.sigma = self.sigma
        if self.curriculum.stage != self.stage:
            self.stage = self.curriculum.stage
            self.sigma = get_stage(self.stage).sigma
            self.exposure.new_episodes()
            return changes, self.env.set_stage(self.stage, self.sigma)
        return changes, None

    # ------------------------------------------------------------- checkpoints
    def state_dict(self):
        return {"teams": {k: t.state_dict() for k, t in self.teams.items()},
                "curriculum": None if self.curriculum is None else self.curriculum.state_dict(),
                "stage": self.stage, "sigma": self.sigma, "iteration": self.iteration,
                "env_step": self.env_step, "window": [list(o) for o in self.window],
                "torch_rng": torch.get_rng_state(), "gen": self.gen.get_state(),
                "env_rng": json.dumps(self.env.rng.bit_generator.state), "exposure": self.exposure.state_dict()}

    def load_state_dict(self, state):
        for k, team in self.teams.items():
            team.load_state_dict(state["teams"][k])
        if self.curriculum is not None:
            self.curriculum.load_state_dict(state["curriculum"])
        self.stage, self.sigma = state["stage"], state["sigma"]
        self.iteration, self.env_step = state["iteration"], state["env_step"]
        self.window = deque((tuple(o) for o in state["window"]), maxlen=WINDOW_EPISODES)  # (s, c, t, cause)
        torch.set_rng_state(state["torch_rng"])
        self.gen.set_state(state["gen"])
        self.env.rng.bit_generator.state = json.loads(state["env_rng"])
        self.exposure.load_state_dict(state["exposure"])

    def save(self, name):
        """Write a checkpoint atomically (a temporary file, then a rename), and exposure.csv."""
        path = os.path.join(self.cfg.out, name)
        torch.save(self.state_dict(), path + ".tmp")
        os.replace(path + ".tmp", path)
        self.exposure.write_csv(os.path.join(self.cfg.out, "exposure.csv"))
        return path


LOSS_KEYS = ("drone_policy_loss", "arm_policy_loss", "wind_policy_loss", "value_loss_A", "value_loss_B",
             "drone_entropy", "arm_entropy", "wind_entropy", "drone_approx_kl", "arm_approx_kl", "wind_approx_kl")
TIMING_KEYS = ("wall_s", "steps_per_s")  # the only columns that differ between same-seed runs
CRASH_KEYS = tuple(f"crash_{cause}" for cause in ce.CRASH_CAUSES[1:])  # bounds, deck, arm, flip
PROGRESS_KEYS = (("iteration", "env_step", "stage", "sigma", "r_bar", "success", "crash", "timeout")
                 + CRASH_KEYS + ("episodes",) + tuple(f"r_{t}" for t in ce.rewards.TEAM_A_TERMS + ce.rewards.TEAM_B_TERMS)
                 + LOSS_KEYS + TIMING_KEYS)
TRANSITION_KEYS = ("batch", "env_step", "from_stage", "to_stage", "r_bar")


def append_csv(path, keys, row):
    new = not os.path.exists(path)
    with open(path, "a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=keys)
        if new:
            writer.writeheader()
        writer.writerow({k: row.get(k, "") for k in keys})


def truncate_csv(path, keep):
    """Drop rows after the last checkpointed iteration (a resumed run repeats none); returns
    the rows kept."""
    if not os.path.exists(path):
        return []
    with open(path) as f:
        rows = list(csv.DictReader(f))
    kept = [r for r in rows if keep(r)]
    fields = rows[0].keys() if rows else None
    with open(path, "w", newline="") as f:
        if fields:
            writer = csv.DictWriter(f, fieldnames=list(fields))
            writer.writeheader()
            writer.writerows(kept)
    return kept


def config_to_json(cfg):
    return json.dumps(dataclasses.asdict(cfg), indent=2, sort_keys=True)


class StopRequest:
    """SIGINT handler: the first Ctrl-C asks to stop after the current iteration (which is then
    saved); a second one stops at once, keeping the last checkpoint as it is."""

    def __init__(self):
        self.requested = False

    def __call__(self, signum, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True


RUN_FILES = ("config.json", "progress.csv", "transitions.csv", "exposure.csv", "checkpoint.pt")


def prepare_run_folder(out, overwrite):
    """Make the run folder of a fresh run. One that already holds a run is an error (so that
    a finished run is never appended to or overwritten by accident) unless ``overwrite``,
    which deletes that run's files first."""
    os.makedirs(out, exist_ok=True)
    old = [f for f in os.listdir(out) if f in RUN_FILES or (f.startswith("checkpoint_stage") and f.endswith(".pt"))]
    if old and not overwrite:
        raise ValueError(f"{out} already holds a run ({', '.join(sorted(old))}): continue it with "
                         f"--resume {out}, or start it again with --overwrite.")
    for f in old:
        os.remove(os.path.join(out, f))


def load_checkpoint(trainer, path):
    """Restore a Trainer from a checkpoint; one that does not fit this version is a clear error."""
    state = torch.load(path, weights_only=True)
    if "exposure" not in state:  # written before the exposure histograms existed
        print(f"{path} has no exposure histograms (an older checkpoint): they restart empty", file=sys.stderr)
        state["exposure"] = Exposure(ce.CONTROL_DT_S).state_dict()
    load_fitting(lambda: trainer.load_state_dict(state), path)


def train(cfg, resume=False, progress=True, overwrite=False):
    """Train one run to ``cfg.total_steps``; returns the Trainer. Ctrl-C saves and stops
    (``trainer.stopped`` is then True)."""
    from tqdm import tqdm

    if not resume:
        prepare_run_folder(cfg.out, overwrite)
    trainer = Trainer(cfg)
    ckpt = os.path.join(cfg.out, "checkpoint.pt")
    wall_before = 0.0  # the run's own clock: a resumed run carries on from its kept rows' time
    if resume:
        load_checkpoint(trainer, ckpt)
        last = trainer.iteration
        kept = truncate_csv(os.path.join(cfg.out, "progress.csv"), lambda r: int(r["iteration"]) <= last)
        wall_before = float(kept[-1]["wall_s"]) if kept else 0.0
        truncate_csv(os.path.join(cfg.out, "transitions.csv"),
                     lambda r: int(r["env_step"]) <= trainer.env_step)
    with open(os.path.join(cfg.out, "config.json"), "w") as f:
        f.write(config_to_json(cfg))
    if not os.path.exists(os.path.join(cfg.out, "transitions.csv")):  # a header, even if no stage changes
        with open(os.path.join(cfg.out, "transitions.csv"), "w") as f:
            f.write(",".join(TRANSITION_KEYS) + "\n")
    obs = trainer.env.set_stage(trainer.stage, trainer.sigma)
    bar = tqdm(total=cfg.total_steps, initial=min(trainer.env_step, cfg.total_steps), unit="step",
               unit_scale=True, disable=not progress, dynamic_ncols=True)
    header = (f"{'iter':>6} {'env_step':>11} {'stage':>5} {'sigma':>6} {'r_bar':>5} {'succ':>5} "
              f"{'crash':>5} {'tmout':>5} {'r_A':>7} {'steps/s':>8}")
    bar.write(header)
    start = time.perf_counter()
    steps_at_start = trainer.env_step
    stop = StopRequest()
    previous_handler = signal.signal(signal.SIGINT, stop)
    try:
        while trainer.env_step < cfg.total_steps and not stop.requested:
            t0 = time.perf_counter()
            batch, outcomes, next_obs = trainer.rollout(obs)
            logs = trainer.update(batch)
            trainer.iteration += 1
            trainer.env_step += cfg.steps_per_iter
            trainer.window.extend(outcomes)
            changes, reset_obs = trainer.advance_curriculum(outcomes)
            obs = next_obs if reset_obs is None else reset_obs
            row = progress_row(trainer, batch, logs, outcomes, time.perf_counter() - t0,
                               wall_before + time.perf_counter() - start)
            append_csv(os.path.join(cfg.out, "progress.csv"), PROGRESS_KEYS, row)
            for change in changes:
                append_csv(os.path.join(cfg.out, "transitions.csv"), TRANSITION_KEYS, change)
                trainer.save(f"checkpoint_stage{change['to_stage']}_step{change['env_step']}.pt")
            if changes or trainer.iteration % cfg.checkpoint_every == 0:
                trainer.save("checkpoint.pt")
            bar.update(cfg.steps_per_iter)
            bar.set_postfix_str(f"stage {row['stage']} S/C/T {row['success']:.2f}/{row['crash']:.2f}/"
                                f"{row['timeout']:.2f} sigma {row['sigma']:.2f}")
            bar.write(f"{row['iteration']:>6} {row['env_step']:>11,} {row['stage']:>5} {row['sigma']:>6.2f} "
                      f"{row['r_bar']:>5.2f} {row['success']:>5.2f} {row['crash']:>5.2f} "
                      f"{row['timeout']:>5.2f} {row['r_A']:>7.3f} {row['steps_per_s']:>8,.0f}")
        trainer.save("checkpoint.pt")
        trainer.stopped = stop.requested
        if stop.requested:
            bar.write(f"interrupted: saved the last complete iteration ({trainer.iteration}) to {ckpt}; "
                      f"continue with --resume {cfg.out}")
    except KeyboardInterrupt:
        bar.write(f"stopped at once: {ckpt} keeps its last save; --resume continues from there")
        raise
    finally:
        signal.signal(signal.SIGINT, previous_handler)
        bar.close()
        trainer.env.close()
    elapsed = time.perf_counter() - start
    print(f"run folder {cfg.out}: {trainer.env_step:,} env steps, stage {trainer.stage}, "
          f"{(trainer.env_step - steps_at_start) / max(elapsed, 1e-9):,.0f} steps/s over {elapsed / 60:.1f} min")
    return trainer


def progress_row(trainer, batch, logs, outcomes, iter_s, wall_s):
    window = np.array(trainer.window, dtype=float).reshape(-1, 4)  # success, crash, timeout, cause
    rates = window[:, :3].mean(0) if len(window) else np.full(3, np.nan)
    causes = {key: float(np.mean(window[:, 3] == k)) if len(window) else np.nan
              for k, key in enumerate(CRASH_KEYS, start=1)}
    row = {"iteration": trainer.iteration, "env_step": trainer.env_step, "stage": trainer.stage,
           "sigma": trainer.sigma, "r_bar": trainer.curriculum.r_bar if trainer.curriculum else np.nan,
           "success": rates[0], "crash": rates[1], "timeout": rates[2], **causes, "episodes": len(outcomes),
           "steps_per_s": trainer.cfg.steps_per_iter / iter_s, "wall_s": wall_s}
    row.update({f"r_{k}": v for k, v in batch["terms"].items()})
    row["r_A"] = float(batch["reward"]["A"].mean())
    row.update(logs)
    return row


def parse_train_args(argv):
    parser = argparse.ArgumentParser(prog="harlac.py train", description="Train HARL-AC, DR or Baseline SS4 "
                                     "(Sec. 3.4-4.2). Every flag defaults to the paper's / the kit's run.")
    defaults = TrainConfig()
    for f in dataclasses.fields(TrainConfig):
        if f.name == "happo":
            continue
        flag = "--" + f.name.replace("_", "-")
        kind = type(getattr(defaults, f.name))
        extra = {"choices": ce.METHODS} if f.name == "method" else {}
        shown = "" if f.name == "out" else f" (default: {getattr(defaults, f.name)})"
        if kind is bool:  # --x / --no-x; not given leaves the default (or the run's)
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=None,
                                help=HELP[f.name] + shown)
            continue
        parser.add_argument(flag, type=kind, default=None, help=HELP[f.name] + shown, **extra)
    parser.add_argument("--resume", metavar="DIR", default=None,
                        help="continue the run in DIR from its last checkpoint; other flags must match "
                             "its config.json (only --total-steps may change)")
    parser.add_argument("--overwrite", action="store_true",
                        help="start a fresh run in --out even if it holds one (its files are deleted first)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar (the per-iteration lines stay)")
    args = parser.parse_args(argv)
    if args.resume and args.overwrite:
        parser.error("--resume continues a run and --overwrite deletes it: give one of them.")
    given = {k: v for k, v in vars(args).items() if v is not None and k not in ("resume", "no_progress", "overwrite")}
    if args.resume:
        path = os.path.join(args.resume, "config.json")
        if not os.path.exists(os.path.join(args.resume, "checkpoint.pt")) or not os.path.exists(path):
            parser.error(f"--resume {args.resume}: no config.json and checkpoint.pt there to resume from.")
        with open(path) as f:
            saved = json.load(f)
        clash = {k: (saved[k], v) for k, v in given.items()
                 if k not in ("total_steps", "out") and saved.get(k) != v}
        if clash:
            parser.error("--resume: these flags differ from the run's config.json: " + ", ".join(
                f"{k} (run: {a!r}, given: {b!r})" for k, (a, b) in clash.items()))
        saved.update(given)
        saved["out"] = args.resume  # the folder given, wherever the run was started from
        return train_config_from_json(saved), True, not args.no_progress, False
    try:
        return TrainConfig(**given), False, not args.no_progress, args.overwrite
    except ValueError as e:
        parser.error(str(e))


def train_command(argv):
    """`python harlac.py train`: exit status 0 when the budget is reached, 130 when stopped."""
    cfg, resume, progress, overwrite = parse_train_args(argv)
    try:
        trainer = train(cfg, resume, progress, overwrite)
    except ValueError as e:
        print(f"harlac.py train: {e}", file=sys.stderr)
        return 1
    return 130 if trainer.stopped else 0


def add_eval_flags(parser):
    """The flags `eval` and `reproduce` share: episodes per sea state and the sea states."""
    import evaluation

    parser.add_argument("--episodes", type=int, default=1024, help="eval episodes per sea state (default 1024)")
    parser.add_argument("--sea-states", type=int, nargs="+", default=sorted(evaluation.SEA_STATE_SIGMA),
                        choices=sorted(evaluation.SEA_STATE_SIGMA), metavar="S",
                        help="sea states to evaluate, of 0 4 5 7 8 10 (default: all)")


def eval_command(argv):
    """`python harlac.py eval RUN_DIR`: Sec. 4.3 evaluation across sea states -> eval.csv."""
    import evaluation

    parser = argparse.ArgumentParser(prog="harlac.py eval", description="Evaluate a trained run (mean actions, "
                                     "DR wind, no adversary, waves where the wind blows) at each sea state "
                                     "(Sec. 4.3, Table 2; sigmas of DESIGN 8) and write eval.csv.")
    parser.add_argument("run_dir", nargs="?", help="run folder of `harlac.py train` (its checkpoint.pt)")
    add_eval_flags(parser)
    parser.add_argument("--seed", type=int, default=0, help="seed of the evaluation envs (default 0)")
    parser.add_argument("--num-envs", type=int, default=64, help="scenes simulated together (default 64)")
    parser.add_argument("--policy", choices=("learned", "scripted"), default="learned",
                        help="the run's learned Team A, or the classical scripted controller")
    parser.add_argument("--out", default=None, help="where eval.csv goes (default: RUN_DIR; for "
                        "--policy scripted without RUN_DIR: results/scripted)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if args.episodes < 1 or args.num_envs < 1:
        parser.error("--episodes and --num-envs must be positive.")
    if args.policy == "scripted":
        policy, out = ce.scripted_policy, args.out or args.run_dir or os.path.join("results", "scripted")
    else:
        if not args.run_dir:
            parser.error("RUN_DIR is needed to evaluate a learned policy.")
        try:
            policy = evaluation.load_policy(args.run_dir)
        except (FileNotFoundError, ValueError) as e:
            parser.error(str(e))
        out = args.out or args.run_dir
    exposure = Exposure(ce.CONTROL_DT_S)
    rows = evaluation.evaluate(policy, args.sea_states, args.episodes, args.num_envs, args.seed,
                               progress=not args.no_progress, exposure=exposure)
    for r in rows:  # which policy was evaluated: reproduce re-evaluates a run trained further
        r["checkpoint_step"] = getattr(policy, "env_step", "scripted")
    os.makedirs(out, exist_ok=True)
    evaluation.write_csv(os.path.join(out, "eval.csv"), evaluation.EVAL_KEYS, rows)
    exposure.write_csv(os.path.join(out, "eval_exposure.csv"))
    print(evaluation.format_table(rows))
    print(f"wrote {os.path.join(out, 'eval.csv')}")
    return rows


def reproduce_command(argv):
    """`python harlac.py reproduce`: Sec. 5 comparison, every method x seed, then summary.csv."""
    import evaluation
    import reproduce

    parser = argparse.ArgumentParser(prog="harlac.py reproduce", description="Train and evaluate every method x "
                                     "seed (each job an ordinary train / eval command, in worker processes), then "
                                     "write OUT/summary.csv: median, mean and 95% CI over seeds beside the "
                                     "paper's numbers. Finished jobs are skipped: rerun it to continue.")
    parser.add_argument("--methods", nargs="+", choices=ce.METHODS, default=list(ce.METHODS),
                        help="methods to train (default: all three)")
    parser.add_argument("--seeds", type=int, default=5, help="seeds 0..K-1 per method (default 5)")
    parser.add_argument("--workers", type=int, default=2, help="jobs run at once; one core each (default 2)")
    parser.add_argument("--total-steps", type=int, default=TrainConfig.total_steps,
                        help=f"training budget per run (default {TrainConfig.total_steps:,}, as `train`)")
    add_eval_flags(parser)
    parser.add_argument("--num-envs", type=int, default=TrainConfig.num_envs,
                        help=f"scenes per run, for new runs and eval (default {TrainConfig.num_envs})")
    parser.add_argument("--out", default="results", help="folder of the run folders <method>-seed<k> "
                        "and summary.csv (default results)")
    parser.add_argument("--critic-sees-clock", action=argparse.BooleanOptionalAction, default=True,
                        help="the runs' critics read the episode clock, as `train` does by default; "
                             "--no-critic-sees-clock trains (and accepts) runs with the paper's critics, "
                             "as the committed results/ were trained (default: True)")
    parser.add_argument("--summarize-only", action="store_true",
                        help="run nothing; aggregate the run folders that exist into summary.csv")
    parser.add_argument("--markdown", action="store_true",
                        help="with --summarize-only: print the summary as the README's Markdown tables")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if args.markdown and not args.summarize_only:
        parser.error("--markdown goes with --summarize-only.")
    for name in ("seeds", "workers", "total_steps", "episodes", "num_envs"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be a positive integer.")
    if args.summarize_only:
        rows = reproduce.summarize(args.out, args.methods, args.seeds, args.sea_states, args.total_steps,
                                   args.episodes)
        evaluation.write_csv(os.path.join(args.out, "summary.csv"), reproduce.SUMMARY_KEYS, rows)
        print(reproduce.summary_markdown(rows) if args.markdown else reproduce.format_summary(rows))
        return 0
    try:
        reproduce.reproduce(args.methods, args.seeds, args.workers, args.total_steps, args.episodes,
                            args.sea_states, args.out, args.num_envs, progress=not args.no_progress,
                            critic_sees_clock=args.critic_sees_clock)
    except (RuntimeError, ValueError) as e:
        print(f"harlac.py reproduce: {e}", file=sys.stderr)
        return 1
    return 0


def figures_command(argv):
    """`python harlac.py figures`: every figure of the paper and its equations (figures/)."""
    from figures import make_figures

    parser = argparse.ArgumentParser(prog="harlac.py figures", description="Rebuild every figure (Fig. 1-3, "
                                     "the equation figures, the Sec. 5.1 exposure figure) from the run folders "
                                     "<method>-seed<k> under --results and from the code; see "
                                     "figures/make_figures.py for the list.")
    parser.add_argument("--results", default="results", help="folder of the run folders (default results)")
    parser.add_argument("--out", default="figures", help="where the PNGs go (default figures)")
    args = parser.parse_args(argv)
    try:
        paths = make_figures.make_all(args.results, args.out)
    except make_figures.MissingResults as e:
        print(f"harlac.py figures: {e}", file=sys.stderr)
        return 1
    print("\n".join(f"wrote {p}" for p in paths))
    return 0


def play_command(argv):
    """`python harlac.py play RUN_DIR`: watch a trained Team A catch the drone (GIF or GUI)."""
    import evaluation
    import replay

    parser = argparse.ArgumentParser(prog="harlac.py play", description="Play episodes of a run's trained "
                                     "Team A (mean actions) at one sea state in the evaluation conditions, and "
                                     "write an animated GIF rendered headless (TinyRenderer) or open the GUI.")
    parser.add_argument("run_dir", help="run folder of `harlac.py train` (its checkpoint.pt)")
    parser.add_argument("--sea-state", type=int, default=4, choices=sorted(evaluation.SEA_STATE_SIGMA),
                        metavar="S", help="sea state, of 0 4 5 7 8 10 (default 4)")
    parser.add_argument("--episodes", type=int, default=1, help="episodes to play (default 1)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the scene (default 0)")
    parser.add_argument("--gif", default=None, help="GIF to write (default RUN_DIR/play.gif)")
    parser.add_argument("--first-success", action="store_true",
                        help="keep only the frames of the first successful episode (of --episodes at most)")
    parser.add_argument("--gui", action="store_true", help="show PyBullet's GUI at real time instead of a GIF")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be a positive integer.")
    try:
        policy = evaluation.load_policy(args.run_dir)
    except (FileNotFoundError, ValueError) as e:
        parser.error(str(e))
    outcomes, frames = replay.play(policy, args.sea_state, args.episodes, args.seed, args.gui, args.first_success)
    for k, (outcome, length) in enumerate(outcomes):
        print(f"episode {k}: {outcome} after {length} steps ({length * ce.CONTROL_DT_S:.2f} s)")
    if args.gui:
        return 0
    if not frames:
        print("no successful episode to keep; try more --episodes or another --seed", file=sys.stderr)
        return 1
    path = replay.write_gif(args.gif or os.path.join(args.run_dir, "play.gif"), frames)
    print(f"wrote {path}: {len(frames)} frames")
    return 0


COMMANDS = {"train": train_command, "eval": eval_command,
            "reproduce": reproduce_command, "figures": figures_command, "play": play_command}


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in COMMANDS:
        print(__doc__.strip().splitlines()[0])
        print("\nusage: python harlac.py train [--help] [flags]   train a run (see `train --help`)")
        print("       python harlac.py eval RUN_DIR [--help]      evaluate it across sea states")
        print("       python harlac.py reproduce [--help]         every method x seed, then summary.csv")
        print("       python harlac.py figures [--help]           rebuild every figure from results/")
        print("       python harlac.py play RUN_DIR [--help]      watch a trained policy (GIF or GUI)")
        if argv and argv[0] not in ("-h", "--help"):
            print(f"\nunknown command {argv[0]!r}", file=sys.stderr)
            return 2
        return 0
    try:
        result = COMMANDS[argv[0]](argv[1:])
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return result if isinstance(result, int) else 0


if __name__ == "__main__":
    sys.exit(main())
