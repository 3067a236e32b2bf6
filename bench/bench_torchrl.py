"""Benchmark: frames per second through the TorchRL env (``torchrl_env.py``) against CatchEnv.step.

Run by hand: ``python bench/bench_torchrl.py [--num-envs 64] [--stage 0] [--steps 300]
[--repeats 5] [--pettingzoo-steps 300]``. One ``CatchTorchEnv`` of N scenes; on it, in this
process, in turn:

- ``CatchEnv.step``: its own ``CatchEnv`` stepped with random actions (uniform in [-1, 1], 16
  draws played in a cycle), the cost of the task alone;
- ``rollout``: TorchRL's ``env.rollout(steps, policy, break_when_any_done=False)`` with the same
  actions as tensors (``step_and_maybe_reset``: each ended env reset through the ``"_reset"``
  mask, the frames stacked at the end);
- ``collector``: TorchRL's ``Collector`` with the same policy, ``steps`` frames per env a batch;
- ``PettingZooWrapper``: TorchRL's wrapper over the one-scene ParallelEnv
  (``pettingzoo_env.parallel_env``), ``env.rollout(pettingzoo_steps)`` with TorchRL's random
  actions (0 steps: left out).

A frame is one control step of one env (TorchRL counts frames so). The ways are timed one
after the other in each of ``repeats`` rounds, so that a machine whose load changes slows each
alike: the rates are the medians over the rounds, each ratio the median of a round's ratio to
``CatchEnv.step``'s, by the wall clock and by this process's CPU time (which the other jobs of a
loaded machine change less). All after a warm-up of 150 random-action steps (the arms fall
asleep within 2 s at rest: ``catch_env``).
"""

import argparse
import os
import statistics
import sys
import time
import warnings

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import openmp  # noqa: E402, F401  (before torch loads)

import numpy as np  # noqa: E402
import torch  # noqa: E402

import catch_env as ce  # noqa: E402
import torchrl_env  # noqa: E402

WARMUP_STEPS = 150
DRAWS = 16


class CycledActions:
    """A policy of ``DRAWS`` fixed random actions per group, played in a cycle."""

    def __init__(self, draws):
        self.draws, self.k = draws, 0

    def __call__(self, td):
        draw = self.draws[self.k % len(self.draws)]
        self.k += 1
        for g, a in draw.items():
            td.set((g, "action"), a)
        return td


def timed(fn):
    """(wall seconds, CPU seconds of this process) of ``fn()``."""
    wall, cpu = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - wall, time.process_time() - cpu


def play_catch_env(env, draws, steps):
    for k in range(steps):
        env._env.step({g: a[k % DRAWS] for g, a in draws.items()})


def pettingzoo_env(method, stage):
    """TorchRL's PettingZooWrapper over the one-scene ParallelEnv, warmed up."""
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    import pettingzoo_env as pz

    with warnings.catch_warnings():  # TorchRL names the PettingZoo version its own tests use
        warnings.simplefilter("ignore", UserWarning)
        env = PettingZooWrapper(pz.parallel_env(method=method, stage=stage), seed=0)
    env.rollout(WARMUP_STEPS, break_when_any_done=False)
    return env


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int, default=64, help="scenes N")
    parser.add_argument("--stage", type=int, default=0, help="curriculum stage 0-3 (0: the MAPPO example's)")
    parser.add_argument("--method", default="harl-ac", choices=ce.METHODS, help="wind model")
    parser.add_argument("--steps", type=int, default=300, help="timed control steps per env, each way, each round")
    parser.add_argument("--repeats", type=int, default=5, help="rounds; the medians are shown")
    parser.add_argument("--pettingzoo-steps", type=int, default=300,
                        help="timed frames of the PettingZooWrapper each round (0: left out)")
    args = parser.parse_args()
    from torchrl.collectors import Collector

    torch.set_num_threads(1)
    n = args.num_envs
    env = torchrl_env.CatchTorchEnv(method=args.method, stage=args.stage, num_envs=n, seed=0)
    rng = np.random.default_rng(0)
    draws = {g: rng.uniform(-1.0, 1.0, (DRAWS, n, ce.ACT_DIMS[g])) for g in env.groups}
    policy = CycledActions([{g: torch.as_tensor(a[k], dtype=torch.float32).view(n, 1, -1) for g, a in draws.items()}
                            for k in range(DRAWS)])
    env.rollout(WARMUP_STEPS, policy, break_when_any_done=False)
    collector = Collector(env, policy, frames_per_batch=args.steps * n, total_frames=-1)
    batches = iter(collector)
    ways = {"CatchEnv.step": (args.steps * n, lambda: play_catch_env(env, draws, args.steps)),
            "rollout": (args.steps * n, lambda: env.rollout(args.steps, policy, break_when_any_done=False)),
            "collector": (args.steps * n, lambda: next(batches))}
    if args.pettingzoo_steps:
        one = pettingzoo_env(args.method, args.stage)
        ways["PettingZooWrapper"] = (args.pettingzoo_steps,
                                     lambda: one.rollout(args.pettingzoo_steps, break_when_any_done=False))
    times = {name: [] for name in ways}
    for _ in range(args.repeats):
        for name, (_, fn) in ways.items():
            times[name].append(timed(fn))
    collector.shutdown()
    env.close()
    if args.pettingzoo_steps:
        one.close()
    print(f"method {args.method}, stage {args.stage}, N {n}, {args.steps} random-action steps per env, "
          f"median of {args.repeats} rounds, torch threads {torch.get_num_threads()}")
    print(f"{'':<17} {'frames/s':>9}   {'ratio':>5} {'(CPU time)':>10}")
    base_frames, base = args.steps * n, times["CatchEnv.step"]
    for name, t in times.items():
        frames = ways[name][0]
        rate = statistics.median(frames / wall for wall, _ in t)
        ratio = [statistics.median(frames / x[k] / (base_frames / b[k]) for b, x in zip(base, t))
                 for k in (0, 1)]  # paired: each round's rate over CatchEnv.step's in the same round
        print(f"{name:<17} {rate:>9,.0f}   {ratio[0]:>5.2f} {ratio[1]:>10.2f}")


if __name__ == "__main__":
    main()
