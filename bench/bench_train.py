"""Benchmark: time per training iteration (rollout, update) and the loop's env-steps/s.

Run by hand: ``python bench/bench_train.py [--iterations 8] [--stage 2] [--method harl-ac]
[--minibatches K]``.
It builds the default training run (TrainConfig()), runs a few real iterations (rollout with
sampled actions, GAE, HAPPO update) in the given stage, and, in the same process, times the
bare environment step with the same batch size on hover actions. It prints the time per
iteration of each part, the loop's env-steps/s and its ratio to the bare env-step rate.
"""

import argparse
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import catch_env as ce  # noqa: E402
import config  # noqa: E402
import train  # noqa: E402
from happo import HAPPOConfig  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=8, help="timed training iterations")
    parser.add_argument("--stage", type=int, default=2, help="curriculum stage to train in (0-3)")
    parser.add_argument("--method", default="harl-ac", choices=ce.METHODS, help="training method")
    parser.add_argument("--minibatches", type=int, default=None,
                        help="minibatches per PPO epoch (default: the default HAPPOConfig's)")
    args = parser.parse_args()
    happo = HAPPOConfig() if args.minibatches is None else HAPPOConfig(num_minibatches=args.minibatches)
    cfg = config.TrainConfig(method=args.method, out=tempfile.mkdtemp(), happo=happo)
    trainer = train.Trainer(cfg)
    trainer.stage = args.stage
    obs = trainer.env.set_stage(args.stage)
    t_roll, t_upd = [], []
    for k in range(args.iterations + 1):
        t0 = time.perf_counter()
        batch, _, obs = trainer.rollout(obs)
        t1 = time.perf_counter()
        trainer.update(batch)
        t2 = time.perf_counter()
        if k:  # the first iteration warms up
            t_roll.append(t1 - t0)
            t_upd.append(t2 - t1)
    hover = {a: np.zeros((cfg.num_envs, d)) for a, d in ce.ACT_DIMS.items()}
    t0 = time.perf_counter()
    for _ in range(cfg.rollout_steps):
        trainer.env.step(hover)
    t_env = time.perf_counter() - t0
    trainer.env.close()
    roll, upd = np.mean(t_roll), np.mean(t_upd)
    loop_rate = cfg.steps_per_iter / (roll + upd)
    env_rate = cfg.steps_per_iter / t_env
    print(f"default config: {cfg.num_envs} envs x {cfg.rollout_steps} steps = {cfg.steps_per_iter} "
          f"samples per iteration, {cfg.happo.epochs} epochs x {cfg.happo.num_minibatches} minibatches, "
          f"torch threads {cfg.torch_threads}; method {cfg.method}, stage {args.stage}")
    print(f"rollout  {roll * 1e3:8.0f} ms/iter   (env step alone {t_env * 1e3:6.0f} ms)")
    print(f"update   {upd * 1e3:8.0f} ms/iter   ({upd / cfg.steps_per_iter * 1e6:.0f} us per sample)")
    print(f"loop     {loop_rate:8,.0f} env-steps/s")
    print(f"bare env {env_rate:8,.0f} env-steps/s   ratio loop/env {loop_rate / env_rate:.2f}")


if __name__ == "__main__":
    main()
