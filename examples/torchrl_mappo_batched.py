"""MAPPO with TorchRL on the batched catch task (``torchrl_env.CatchTorchEnv``, 64 scenes at once).

Run from any directory: ``python examples/torchrl_mappo_batched.py`` (``--help`` lists the
flags). It trains Team A with TorchRL's parts: the ``Collector`` over the batched env, the
multi-agent GAE (``MultiAgentGAE``) and the clipped PPO loss of MAPPO (``MAPPOLoss``), with
its value normalisation (``RunningValueNorm``):

- one group per agent (``drone``, ``arm``, ``wind``), each with its own actor: the kit's
  Gaussian (``networks.Actor``: a tanh-bounded mean, a state-independent std starting at
  exp(-0.5), running normalisation of its inputs), whose draws the env clips to [-1, 1];
- one Team A critic on ``state`` (drone ++ arm observations ++ the episode clock, 62-D),
  which every Team A group's advantage comes from (they share the reward r_A): MAPPO. It
  predicts normalised returns, and a ``RunningValueNorm`` maps them to return units for GAE
  and back for the loss, as the kit's critics do (``happo.py``);
- the wind held at zero: no mean wind (the Dryden turbulence of stages 2-3 stays). In stages
  0-1 the wind has no effect at all; a wind that learns at its decisions, on the ParallelEnv,
  is ``examples/torchrl_mappo.py --wind learn``;
- the kit's settings (``hyperparameters.HAPPOConfig``, Table 3: learning rate 5e-4, 5 epochs
  of 2 minibatches over batches of 64 envs x 128 steps, clip 0.2, entropy 0.006, gradient
  norm 10, gamma 0.99, lambda 0.95), a time-out terminal (the critic sees the clock,
  ``trainer.bootstraps_time_outs``), and in stage 0 the drone alone learning (Sec. 3.4).

One line per iteration: the frames so far, the episodes ended so far, the success, crash and
time-out rates of the last 512 (the kit's window, ``progress.WINDOW_EPISODES``), Team A's mean
reward per frame and the iteration's frames per second (collection and update); then the
total time.
"""

import argparse
import os
import sys
import time
from collections import deque

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import openmp  # noqa: E402, F401  (before torch loads)

from hyperparameters import HAPPOConfig  # noqa: E402

KIT = HAPPOConfig()
OUTCOME_KEYS = ("success", "crash", "timeout")


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    add = lambda name, kind, default, text: parser.add_argument(  # noqa: E731
        name, type=kind, default=default, help=f"{text} (default {default})")
    add("--frames", int, 1_500_000, "env frames (control steps of all envs together) to train for")
    add("--minutes", float, 15.0, "stop after this many minutes of wall time (0: no limit)")
    add("--stage", int, 0, "curriculum stage of Table 1, 0-3 (0: the drone alone, no wind)")
    add("--num-envs", int, 64, "scenes stepped together")
    add("--rollout-steps", int, 128, "control steps per env per iteration")
    add("--epochs", int, KIT.epochs, "PPO epochs over each batch")
    add("--minibatches", int, KIT.num_minibatches, "minibatches per epoch")
    add("--lr", float, KIT.actor_lr, "Adam learning rate of every actor and the critic")
    add("--entropy-coef", float, KIT.entropy_coef, "entropy bonus weight")
    add("--seed", int, 0, "seed of torch and of the env")
    args = parser.parse_args(argv)
    for name in ("frames", "num_envs", "rollout_steps", "epochs", "minibatches"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be a positive integer; got {getattr(args, name)}.")
    if not 0 <= args.stage <= 3:
        parser.error(f"--stage must be a curriculum stage 0-3 (Table 1); got {args.stage}.")
    if args.minutes < 0 or args.seed < 0 or args.lr <= 0:
        parser.error("--minutes and --seed must be non-negative, --lr positive.")
    return args


def make_actor(env, group):
    """The group's policy: the kit's Gaussian actor as a TorchRL ``ProbabilisticActor``."""
    import torch
    from tensordict.nn import TensorDictModule
    from torchrl.modules import IndependentNormal, ProbabilisticActor

    import population

    spec = env.full_action_spec[group, "action"]
    net = population.make_actor(env.full_observation_spec[group, "observation"].shape[-1], spec.shape[-1], KIT)

    class LocScale(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.net = net

        def forward(self, obs):
            loc = self.net.mean(obs)
            return loc, self.net.std().expand_as(loc)

    module = TensorDictModule(LocScale(), in_keys=[(group, "observation")], out_keys=[(group, "loc"), (group, "scale")])
    actor = ProbabilisticActor(module, spec=spec, in_keys=[(group, "loc"), (group, "scale")],
                               out_keys=[(group, "action")], distribution_class=IndependentNormal,
                               return_log_prob=True, log_prob_key=(group, "action_log_prob"))
    return actor, net


def make_critic(env, groups):
    """Team A's critic on ``state``: normalised returns, in return units through ``value_norm``;
    one ``(g, "state_value")`` per group (N, 1, 1)."""
    import torch
    from tensordict.nn import TensorDictModule
    from torchrl.modules import RunningValueNorm

    import networks

    net, value_norm = networks.Critic(env.full_observation_spec["state"].shape[-1], KIT), RunningValueNorm(shape=1)

    class Value(torch.nn.Module):
        def forward(self, state):
            v = value_norm.denormalize(net(state).unsqueeze(-1)).unsqueeze(-2)  # (..., 1 agent, 1)
            return (v,) * len(groups)

    module = TensorDictModule(Value(), in_keys=["state"], out_keys=[(g, "state_value") for g in groups])
    return module, net, value_norm


def make_loss(actor, critic, group, value_norm, with_critic, entropy_coef):
    """TorchRL's MAPPO loss on a group's keys (the critic's loss in one group's only); its GAE
    reads the env's done as terminated too (a time-out is terminal)."""
    from torchrl.objectives import ValueEstimators
    from torchrl.objectives.multiagent import MAPPOLoss

    loss = MAPPOLoss(actor, critic, value_norm=value_norm, clip_epsilon=KIT.clip, clip_value=KIT.clip,
                     entropy_coeff=entropy_coef, critic_coeff=KIT.value_loss_coef if with_critic else 0.0,
                     loss_critic_type="l2", functional=False)
    loss.set_keys(reward=(group, "reward"), action=(group, "action"), sample_log_prob=(group, "action_log_prob"),
                  value=(group, "state_value"), advantage=(group, "advantage"),
                  value_target=(group, "value_target"), done="done", terminated="done")
    loss.make_value_estimator(ValueEstimators.MAGAE, gamma=KIT.gamma, lmbda=KIT.lam)
    return loss


def update(batch, losses, optims, nets, epochs, minibatches):
    """GAE on Team A's critic, then ``epochs`` of ``minibatches`` MAPPO steps of every learning
    group (one Adam per network, each network's gradient clipped to the kit's norm)."""
    import torch

    with torch.no_grad():
        losses["drone"].value_estimator(batch)  # Team A's advantage, from the shared critic
    for g in losses:
        batch[g, "advantage"] = batch["drone", "advantage"]
    flat = batch.reshape(-1).detach()  # the estimator's values keep a graph: the old values, fixed
    for _ in range(epochs):
        for idx in torch.randperm(len(flat)).chunk(minibatches):
            part = flat[idx]
            total = sum(v for loss in losses.values() for k, v in loss(part).items() if k.startswith("loss_"))
            for opt in optims.values():
                opt.zero_grad()
            total.backward()
            for k, opt in optims.items():
                torch.nn.utils.clip_grad_norm_(nets[k].parameters(), KIT.max_grad_norm)
                opt.step()
    for g in losses:  # the normalisers see the batch after the update, as in train.py
        nets[g].obs_norm.update(flat[g, "observation"].reshape(-1, flat[g, "observation"].shape[-1]))
    nets["critic"].obs_norm.update(flat["state"])


def train(args, rows, log=print):
    """Train to ``args.frames`` (or ``args.minutes``), appending to ``rows`` one dict per iteration
    (frames, episodes, the window's size, success, crash, timeout, r_A, fps, seconds); ``log`` gets
    each line."""
    import torch
    from tensordict.nn import TensorDictModule, TensorDictSequential
    from torchrl.collectors import Collector

    import happo
    import torchrl_env
    from progress import WINDOW_EPISODES

    torch.manual_seed(args.seed)
    torch.set_num_threads(1)
    env = torchrl_env.CatchTorchEnv(stage=args.stage, num_envs=args.num_envs, seed=args.seed)
    learners = ("drone",) if args.stage == 0 else ("drone", "arm")  # Sec. 3.4: stage 0 trains the drone alone
    actors, nets = {}, {}
    for g in ("drone", "arm"):
        actors[g], nets[g] = make_actor(env, g)
    critic, nets["critic"], value_norm = make_critic(env, ("drone", "arm"))
    losses = {g: make_loss(actors[g], critic, g, value_norm, g == "drone", args.entropy_coef) for g in learners}
    wind = TensorDictModule(lambda obs: torch.zeros(*obs.shape[:-1], 3), in_keys=[("wind", "observation")],
                            out_keys=[("wind", "action")])
    optims = {k: happo.adam(nets[k], args.lr) for k in (*learners, "critic")}
    frames_per_batch = args.num_envs * args.rollout_steps
    budget = -(-args.frames // frames_per_batch) * frames_per_batch  # whole batches, at least args.frames
    collector = Collector(env, TensorDictSequential(actors["drone"], actors["arm"], wind),
                          frames_per_batch=frames_per_batch, total_frames=budget, auto_register_policy_transforms=False)
    log(f"{'iter':>5} {'frames':>10} {'episodes':>8} {'succ':>5} {'crash':>5} {'tmout':>5} {'r_A':>7} {'frames/s':>8}")
    window, episodes = deque(maxlen=WINDOW_EPISODES), 0
    start = t0 = time.perf_counter()
    try:
        for it, batch in enumerate(collector, 1):  # (N, T)
            done, info = batch["next", "done"].reshape(-1), batch["next", "info"].reshape(-1)
            window.extend(tuple(bool(info[k][i]) for k in OUTCOME_KEYS) for i in torch.nonzero(done).flatten().tolist())
            episodes += int(done.sum())
            update(batch, losses, optims, nets, args.epochs, args.minibatches)
            now = time.perf_counter()
            rates = [sum(e[k] for e in window) / max(len(window), 1) for k in range(3)]
            rows.append({"iteration": it, "frames": it * frames_per_batch, "episodes": episodes, "window": len(window),
                         **dict(zip(OUTCOME_KEYS, rates)), "r_A": float(batch["next", "drone", "reward"].mean()),
                         "fps": frames_per_batch / (now - t0), "seconds": now - start})
            log(f"{it:>5} {it * frames_per_batch:>10,} {episodes:>8,} {rates[0]:>5.2f} {rates[1]:>5.2f} "
                f"{rates[2]:>5.2f} {rows[-1]['r_A']:>7.3f} {rows[-1]['fps']:>8,.0f}")
            t0 = now
            if args.minutes and now - start >= 60.0 * args.minutes:
                break
    finally:
        collector.shutdown()
        env.close()


def summary(row):
    """The closing line, of the last iteration's row: frames, minutes, frames per second, success."""
    return (f"{row['frames']:,} frames in {row['seconds'] / 60:.1f} min ({row['frames'] / row['seconds']:,.0f} "
            f"frames/s): success {row['success']:.2f} of the last {row['window']} episodes")


def main(argv=None):
    args, rows = parse_args(argv), []
    try:
        train(args, rows)
    except KeyboardInterrupt:
        print("stopped (Ctrl-C): nothing is saved")
    print(summary(rows[-1]) if rows else "no iteration finished")


if __name__ == "__main__":
    main()
