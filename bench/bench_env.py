"""Benchmark: env-steps per second of CatchEnv.step against the bare simulator step.

Run by hand: ``python bench/bench_env.py [--stage 2] [--steps 300] [--sizes 16 64 128]``.
For each batch size N it times ``CatchEnv.step`` (hover actions, all agents on) and then,
in the same process and on the same scene, a loop that only calls ``stepSimulation``. In
the bare loop gravity is switched off so the drones float where ``step`` left them (the
same bodies, shapes, motors and contacts, with no thrust to apply), instead of falling onto
the arms and adding contacts the real loop does not have. It prints both rates and their
ratio (env time / bare time: 1.0 would be a free environment).
"""

import argparse
import os
import sys
import time

import numpy as np
import pybullet as p

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import catch_env as ce  # noqa: E402


def bench(num_envs, stage, steps, method):
    env = ce.CatchEnv(num_envs, stage=stage, method=method, seed=0)
    env.reset()
    rng = np.random.default_rng(0)
    actions = [{k: rng.uniform(-0.05, 0.05, (num_envs, d)) for k, d in ce.ACT_DIMS.items()}
               for _ in range(16)]
    for k in range(20):
        env.step(actions[k % 16])
    t0 = time.perf_counter()
    for k in range(steps):
        env.step(actions[k % 16])
    t_env = time.perf_counter() - t0
    p.setGravity(0, 0, 0, physicsClientId=env.client)
    t0 = time.perf_counter()
    for _ in range(steps):
        p.stepSimulation(physicsClientId=env.client)
    t_bare = time.perf_counter() - t0
    env.close()
    return num_envs * steps / t_env, num_envs * steps / t_bare


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stage", type=int, default=2, help="curriculum stage 0-3 (3 adds deck motion)")
    parser.add_argument("--method", default="harl-ac", choices=ce.METHODS, help="wind model")
    parser.add_argument("--steps", type=int, default=300, help="timed control steps per size")
    parser.add_argument("--sizes", type=int, nargs="+", default=[16, 64, 128], help="batch sizes N")
    args = parser.parse_args()
    print(f"stage {args.stage}, method {args.method}, {args.steps} steps per size, "
          f"dt {ce.CONTROL_DT_S} s x {ce.PHYSICS_SUBSTEPS} substep(s)")
    print(f"{'N':>5} {'env steps/s':>12} {'bare steps/s':>13} {'ratio':>6}")
    for n in args.sizes:
        env_rate, bare_rate = bench(n, args.stage, args.steps, args.method)
        print(f"{n:>5} {env_rate:>12,.0f} {bare_rate:>13,.0f} {bare_rate / env_rate:>6.2f}")


if __name__ == "__main__":
    main()
