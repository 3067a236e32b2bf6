"""MAPPO with TorchRL on the catch task's PettingZoo ParallelEnv: a group per agent, Team A's
critic on its state, the wind learning at its decisions or held at zero.

Run from any directory: ``python examples/torchrl_mappo.py`` (``--help`` lists the flags). It
wraps ``pettingzoo_env.parallel_env(wind_acts="decisions")`` in TorchRL's ``PettingZooWrapper``
(``use_mask=True``: the wind is in ``agents`` only where its action counts; ``return_state``:
Team A's 62-D state) and trains with TorchRL's collector, GAE and clipped PPO loss:

- one group per agent (``drone``, ``arm``, ``wind``): Team A's 23-D and 37-D observations do
  not stack into one group;
- the drone's and the arm's actors (TanhNormal in the action box) share one Team A critic on
  ``state`` and so one advantage (they share the reward r_A): MAPPO;
- ``--wind learn``: the wind's actor and its critic on Team B's 21-D state
  (``infos["team_state"]``) learn from its decisions alone, each paid r_B summed over the 25
  steps it held its action (``wind_decisions``; the env puts the sum on the step before the
  wind acts again), the semi-MDP Team B learns in the kit (``decisions.py``); ``--wind zero``
  holds its action at 0 (no mean wind; the Dryden turbulence stays).

One line per batch: the frames so far, the episodes that ended in the batch and their success,
crash and time-out rates, and Team A's mean return over them (r_A summed over an episode).
A time-out bootstraps V(final state), TorchRL's default (the kit's trainer ends it instead).
"""

import argparse
import os
import sys
import time
import warnings
from dataclasses import dataclass, field, fields

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import openmp  # noqa: E402, F401  (before torch loads)

WIND_MODES = ("learn", "zero")


@dataclass
class Args:
    """The example's settings; each field's help is its ``--help`` line."""

    frames: int = field(default=1_000_000, metadata={"help": "env frames (control steps) to train for"})
    minutes: float = field(default=0.0, metadata={"help": "stop after this many minutes of wall time (0: no limit)"})
    frames_per_batch: int = field(default=2_000, metadata={"help": "frames collected per PPO update"})
    stage: int = field(default=0, metadata={"help": "curriculum stage of Table 1, 0-3 (0: the drone alone, no wind)"})
    wind: str = field(default="learn", metadata={"help": "learn: the wind's actor learns at its decisions; "
                                                         "zero: its action is held at 0"})
    epochs: int = field(default=5, metadata={"help": "PPO epochs over each batch"})
    minibatch: int = field(default=500, metadata={"help": "frames per minibatch (the wind's decisions: one batch)"})
    lr: float = field(default=3e-4, metadata={"help": "Adam learning rate of every actor and critic"})
    gamma: float = field(default=0.99, metadata={"help": "discount per step (the wind's: per decision)"})
    lam: float = field(default=0.95, metadata={"help": "GAE lambda"})
    clip: float = field(default=0.2, metadata={"help": "PPO clip epsilon"})
    entropy_coef: float = field(default=1e-3, metadata={"help": "entropy bonus weight"})
    hidden: int = field(default=128, metadata={"help": "units of the two hidden layers of each network"})
    seed: int = field(default=0, metadata={"help": "seed of torch and of the env's first episode"})
    torch_threads: int = field(default=1, metadata={"help": "torch CPU threads"})

    def __post_init__(self):
        for name in ("frames", "frames_per_batch", "epochs", "minibatch", "hidden", "torch_threads"):
            if getattr(self, name) < 1:
                raise ValueError(f"--{name.replace('_', '-')} must be a positive integer; got {getattr(self, name)}.")
        if self.wind not in WIND_MODES:
            raise ValueError(f"--wind must be one of {', '.join(WIND_MODES)}; got {self.wind!r}.")
        if not 0 <= self.stage <= 3:
            raise ValueError(f"--stage must be a curriculum stage 0-3 (Table 1); got {self.stage}.")
        for name in ("minutes", "seed"):
            if getattr(self, name) < 0:
                raise ValueError(f"--{name} must be non-negative; got {getattr(self, name)}.")


def parse_args(argv=None):
    """``Args`` from the command line: one flag per field, its help from the field's metadata."""
    parser = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    for f in fields(Args):
        parser.add_argument(f"--{f.name.replace('_', '-')}", type=type(f.default), default=f.default,
                            help=f"{f.metadata['help']} (default {f.default})")
    try:
        return Args(**vars(parser.parse_args(argv)))
    except ValueError as e:
        parser.error(str(e))


def make_env(args):
    """The ParallelEnv in TorchRL: a group per agent, the wind masked between its decisions."""
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    import pettingzoo_env

    with warnings.catch_warnings():  # TorchRL names the PettingZoo version its own tests use
        warnings.simplefilter("ignore", UserWarning)
        return PettingZooWrapper(pettingzoo_env.parallel_env(stage=args.stage, wind_acts="decisions"),
                                 use_mask=True, return_state=True, seed=args.seed)


def make_actor(env, group, hidden):
    """A group's Gaussian actor, squashed into its action box (TanhNormal)."""
    from tensordict.nn import NormalParamExtractor, TensorDictModule
    from torch import nn
    from torchrl.modules import MLP, ProbabilisticActor, TanhNormal

    spec = env.full_action_spec[group, "action"]
    net = nn.Sequential(MLP(in_features=env.observation_spec[group, "observation"].shape[-1],
                            out_features=2 * spec.shape[-1], num_cells=[hidden, hidden], activation_class=nn.Tanh),
                        NormalParamExtractor())
    module = TensorDictModule(net, in_keys=[(group, "observation")], out_keys=[(group, "loc"), (group, "scale")])
    return ProbabilisticActor(module, spec=spec, in_keys=[(group, "loc"), (group, "scale")],
                              out_keys=[(group, "action")], distribution_class=TanhNormal,
                              distribution_kwargs={"low": spec.space.low, "high": spec.space.high},
                              return_log_prob=True, log_prob_key=(group, "action_log_prob"))




def make_loss(actor, critic, group, args):
    """TorchRL's clipped PPO loss on a group's keys, with its GAE."""
    from torchrl.objectives import ClipPPOLoss, ValueEstimators

    loss = ClipPPOLoss(actor, critic, clip_epsilon=args.clip, entropy_coeff=args.entropy_coef,
                       normalize_advantage=True, functional=False)
    loss.set_keys(reward=(group, "reward"), action=(group, "action"), sample_log_prob=(group, "action_log_prob"),
                  value=(group, "state_value"), done=(group, "done"), terminated=(group, "terminated"),
                  advantage=(group, "advantage"), value_target=(group, "value_target"))
    loss.make_value_estimator(ValueEstimators.GAE, gamma=args.gamma, lmbda=args.lam)
    return loss


def wind_decisions(batch):
    """The wind's decisions of a batch (T frames) as TorchRL transitions, (D,): each decision's
    frame, its reward the wind's rewards summed over the frames it held the action, and its
    ``next`` the frame where the wind is asked again or the episode ends. A decision whose
    held frames run past the batch is left out (``decisions.py``)."""
    import torch

    acts = batch["wind", "mask"].reshape(-1)
    closes = (batch["next", "wind", "mask"].reshape(-1) | batch["next", "done"].reshape(-1))
    starts = torch.nonzero(acts).flatten()
    ends = torch.nonzero(closes).flatten()
    last = torch.searchsorted(ends, starts)  # the first closing frame at or after each decision
    keep = last < len(ends)
    starts, ends = starts[keep], ends[last[keep]]
    reward = batch["next", "wind", "reward"].reshape(-1).cumsum(0)
    held = reward[ends] - torch.where(starts > 0, reward[starts - 1], torch.zeros_like(starts, dtype=reward.dtype))
    out = batch[starts].select("wind").clone()
    out["next"] = batch["next"][ends].select("wind", "done", "terminated").clone()
    out["next", "wind", "reward"] = held.reshape(-1, 1, 1)
    return out


def outcomes_and_returns(batch, running):
    """The ended episodes of a batch: (success, crash, timeout) flags and Team A's return of each;
    ``running`` carries the return of the episode in progress from batch to batch."""
    info = batch["next", "drone", "info"]
    rewards = batch["next", "drone", "reward"].reshape(-1).tolist()
    done = batch["next", "done"].reshape(-1).tolist()
    ended, returns = [], []
    for t, (r, d) in enumerate(zip(rewards, done)):
        running += r
        if d:
            ended.append(tuple(bool(info[k][t].item()) for k in ("success", "crash", "timeout")))
            returns.append(running)
            running = 0.0
    return ended, returns, running


def train(args, log=print):
    """Train to ``args.frames`` (or ``args.minutes``); ``log`` gets each printed line. Returns
    the rows (one per batch: frames, episodes, success, crash, timeout, return_A, seconds)."""
    import torch
    from torch import nn
    from torchrl.collectors import Collector
    from tensordict.nn import TensorDictModule, TensorDictSequential
    from torchrl.modules import MLP

    torch.manual_seed(args.seed)
    torch.set_num_threads(args.torch_threads)
    env = make_env(args)
    actors = {g: make_actor(env, g, args.hidden) for g in ("drone", "arm")}
    team_a = MLP(in_features=env.observation_spec["state"].shape[-1], out_features=1, num_cells=[args.hidden] * 2,
                 activation_class=nn.Tanh)
    team_a = nn.Sequential(team_a, nn.Unflatten(-1, (1, 1)))  # (T, 1) -> (T, 1 agent, 1), the groups' value shape
    losses = {g: make_loss(actors[g], TensorDictModule(team_a, in_keys=["state"], out_keys=[(g, "state_value")]), g,
                           args) for g in actors}
    if args.wind == "learn":
        actors["wind"] = make_actor(env, "wind", args.hidden)
        team_b = MLP(in_features=env.observation_spec["wind", "info", "team_state"].shape[-1], out_features=1,
                     num_cells=[args.hidden] * 2, activation_class=nn.Tanh)
        critic = TensorDictModule(team_b, in_keys=[("wind", "info", "team_state")], out_keys=[("wind", "state_value")])
        losses["wind"] = make_loss(actors["wind"], critic, "wind", args)
        wind_policy = actors["wind"]
    else:
        wind_policy = TensorDictModule(lambda o: torch.zeros(*o.shape[:-1], 3), in_keys=[("wind", "observation")],
                                       out_keys=[("wind", "action")])
    policy = TensorDictSequential(actors["drone"], actors["arm"], wind_policy)
    params = {id(p): p for loss in losses.values() for p in loss.parameters()}  # Team A's critic once
    optim = torch.optim.Adam(params.values(), lr=args.lr)
    collector = Collector(env, policy, frames_per_batch=args.frames_per_batch, total_frames=args.frames,
                          auto_register_policy_transforms=False)
    header = f"{'frames':>9} {'episodes':>8} {'success':>7} {'crash':>6} {'timeout':>7} {'return_A':>9} {'fps':>6}"
    log(header)
    rows, running, start, frames = [], 0.0, time.perf_counter(), 0
    t0 = start
    for batch in collector:
        frames += batch.numel()
        ended, returns, running = outcomes_and_returns(batch, running)
        data = {g: batch for g in ("drone", "arm")}
        if "wind" in losses:
            data["wind"] = wind_decisions(batch)
        with torch.no_grad():
            for g, loss in losses.items():
                loss.value_estimator(data[g])  # GAE: (group, "advantage"), (group, "value_target")
        for _ in range(args.epochs):
            order = {g: torch.randperm(d.numel()) for g, d in data.items()}
            for k in range(0, args.frames_per_batch, args.minibatch):
                total = 0.0
                for g, loss in losses.items():
                    part = order[g][k:k + args.minibatch] if g != "wind" else order[g]
                    if g == "wind" and (k or len(part) < 2):
                        continue  # the wind's decisions: one minibatch per epoch
                    out = loss(data[g][part])
                    total = total + out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]
                optim.zero_grad()
                total.backward()
                nn.utils.clip_grad_norm_(params.values(), 1.0)
                optim.step()
        now = time.perf_counter()
        n = max(len(ended), 1)
        row = {"frames": frames, "episodes": len(ended), "success": sum(e[0] for e in ended) / n,
               "crash": sum(e[1] for e in ended) / n, "timeout": sum(e[2] for e in ended) / n,
               "return_A": sum(returns) / n, "seconds": now - start}
        rows.append(row)
        log(f"{frames:>9,} {row['episodes']:>8} {row['success']:>7.2f} {row['crash']:>6.2f} {row['timeout']:>7.2f} "
            f"{row['return_A']:>9.2f} {args.frames_per_batch / (now - t0):>6.0f}")
        t0 = now
        if args.minutes and now - start >= 60.0 * args.minutes:
            break
    collector.shutdown()
    env.close()
    return rows


def main(argv=None):
    args = parse_args(argv)
    try:
        rows = train(args)
    except KeyboardInterrupt:
        print("stopped (Ctrl-C): the lines above are what it learned; nothing is saved")
        return
    if rows:
        last = rows[-1]
        print(f"{last['frames']:,} frames in {last['seconds'] / 60:.1f} min: success {last['success']:.2f} "
              f"of the last batch's {last['episodes']} episodes, Team A's return {last['return_A']:.2f}")


if __name__ == "__main__":
    main()
