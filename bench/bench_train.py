"""Benchmark: a training iteration against the ceiling this machine allows it.

Run by hand: ``python bench/bench_train.py [--iterations 4] [--stage 3] [--method harl-ac]
[--torch-threads N] [--update-threads N] [--repeats 3] [--minibatches K]``.

It builds the default training run (``TrainConfig()``), puts it in the given stage and runs a
few real iterations (rollout with sampled actions, GAE, HAPPO update), timing in the same
process:

- ``t_env``: the env steps alone, inside those rollouts (``CatchEnv.step`` timed where the
  rollout calls it, with the rollout's own actions);
- ``t_ref``: a bare torch reference for the update: for every network the update trains (the
  same shapes, the same number of epochs x minibatches of the same size), one forward,
  backward and Adam step of a squared-output loss, with nothing else around it;
- the ceiling of the loop on these threads, ``1 / (t_env + t_ref)`` per sample: an iteration
  cannot take less than its env steps plus its network arithmetic.

It prints the loop's share of that ceiling, the rollout's overhead over its env steps
(``t_rollout / t_env - 1``) and the update's time over its reference (``t_update / t_ref``).
Each figure is the median over ``--repeats`` rounds, each round a fresh set of iterations.
"""

import argparse
import os
import sys
import tempfile
import time

import numpy as np
import torch
from torch import nn

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import catch_env as ce  # noqa: E402
import config  # noqa: E402
import train  # noqa: E402
from curriculum import get_stage  # noqa: E402
from happo import HAPPOConfig  # noqa: E402


def reference_update(shapes, happo, repeats=1):
    """Seconds of a bare forward + backward + Adam step per minibatch for every network of
    ``shapes`` (name -> (in, out, samples per update)), ``happo.epochs`` x
    ``happo.num_minibatches`` times."""
    nets = {}
    for name, (n_in, n_out, samples) in shapes.items():
        batch = max(1, samples // happo.num_minibatches)
        layers, last = [], n_in
        for h in happo.hidden:
            layers += [nn.Linear(last, h), nn.ReLU()]
            last = h
        net = nn.Sequential(*layers, nn.Linear(last, n_out))
        nets[name] = (net, torch.optim.Adam(net.parameters(), lr=happo.actor_lr, eps=1e-5),
                      torch.randn(batch, n_in))
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for net, opt, x in nets.values():
            for _ in range(happo.epochs * happo.num_minibatches):
                opt.zero_grad()
                net(x).pow(2).mean().backward()
                opt.step()
        best = min(best, time.perf_counter() - t0)
    return best


def trained_shapes(trainer, stage, samples):
    """name -> (input, output, samples per update) of every network the update trains in
    ``stage``; ``samples``: team -> its mean samples per update (Team B's decisions when the
    wind holds its actions, decisions.py)."""
    cfg, s = trainer.cfg, get_stage(stage)
    shapes = {}
    for k, team in trainer.teams.items():
        if k == "B" and not s.adversary:
            continue
        for a, actor in team.actors.items():
            if s.arm_frozen and a != "drone":
                continue
            shapes[a] = (actor.obs_norm.mean.numel(), actor.log_std.numel(), samples[k])
        shapes[f"critic_{k}"] = (config.critic_dims(cfg.critic_sees_clock)[k], 1, samples[k])
    return shapes


def one_round(args):
    happo = HAPPOConfig() if args.minibatches is None else HAPPOConfig(num_minibatches=args.minibatches)
    cfg = config.TrainConfig(method=args.method, out=tempfile.mkdtemp(), torch_threads=args.torch_threads,
                             update_threads=args.update_threads or args.torch_threads, happo=happo)
    trainer = train.Trainer(cfg)
    trainer.stage = args.stage
    obs = trainer.env.set_stage(args.stage)
    env_step, t_env = trainer.env.step, [0.0]

    def timed_step(actions):
        t0 = time.perf_counter()
        out = env_step(actions)
        t_env[0] += time.perf_counter() - t0
        return out

    trainer.env.step = timed_step
    t_roll, t_upd, t_envs, samples = [], [], [], {k: [] for k in trainer.teams}
    for k in range(args.iterations + 1):
        t_env[0] = 0.0
        t0 = time.perf_counter()
        batch, _, obs = trainer.rollout(obs)
        t1 = time.perf_counter()
        trainer.update(batch)
        t2 = time.perf_counter()
        if k:  # the first iteration warms up
            t_roll.append(t1 - t0)
            t_upd.append(t2 - t1)
            t_envs.append(t_env[0])
            for team in trainer.teams:
                learn = batch["learn"].get(team)
                samples[team].append(cfg.steps_per_iter if learn is None else int(learn.sum()))
    trainer.env.close()
    torch.set_num_threads(cfg.update_threads)
    mean_samples = {k: int(np.mean(v)) for k, v in samples.items()}
    t_ref = reference_update(trained_shapes(trainer, args.stage, mean_samples), cfg.happo, repeats=3)
    return cfg, np.mean(t_roll), np.mean(t_upd), np.mean(t_envs), t_ref


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=4, help="timed training iterations per round")
    parser.add_argument("--stage", type=int, default=3, choices=range(4), help="curriculum stage to train in")
    parser.add_argument("--method", default="harl-ac", choices=ce.METHODS, help="training method")
    parser.add_argument("--torch-threads", type=int, default=1, help="torch threads of the run (default 1)")
    parser.add_argument("--update-threads", type=int, default=None, help="torch threads of the update "
                        "(default: --torch-threads); the reference runs on the same number")
    parser.add_argument("--repeats", type=int, default=3, help="rounds; each figure is their median")
    parser.add_argument("--minibatches", type=int, default=None,
                        help="minibatches per PPO epoch (default: the default HAPPOConfig's)")
    args = parser.parse_args()
    rounds = [one_round(args) for _ in range(args.repeats)]
    cfg = rounds[0][0]
    roll, upd, env, ref = (float(np.median([r[k] for r in rounds])) for k in range(1, 5))
    n = cfg.steps_per_iter
    print(f"default config: {cfg.num_envs} envs x {cfg.rollout_steps} steps = {n} samples per iteration, "
          f"{cfg.happo.epochs} epochs x {cfg.happo.num_minibatches} minibatches; method {cfg.method}, "
          f"stage {args.stage}, torch threads {cfg.torch_threads} (update {cfg.update_threads}); median of {args.repeats} rounds of "
          f"{args.iterations} iterations")
    print(f"rollout  {roll * 1e3:7.0f} ms/iter   env steps alone {env * 1e3:6.0f} ms   "
          f"overhead {roll / env - 1:6.1%} of the env steps")
    print(f"update   {upd * 1e3:7.0f} ms/iter   bare torch ref  {ref * 1e3:6.0f} ms   "
          f"update / ref {upd / ref:5.2f}")
    print(f"loop     {n / (roll + upd):7,.0f} env-steps/s   ceiling 1 / (t_env + t_ref) {n / (env + ref):7,.0f}   "
          f"share of the ceiling {(env + ref) / (roll + upd):6.1%}")
    for k, (_, r, u, e, f) in enumerate(rounds):
        print(f"  round {k}: rollout {r * 1e3:.0f} (env {e * 1e3:.0f}) update {u * 1e3:.0f} (ref {f * 1e3:.0f}) ms")


if __name__ == "__main__":
    main()
