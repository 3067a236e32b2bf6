"""Benchmark: env-steps per second of CatchEnv.step against the bare simulator step.

Run by hand: ``python bench/bench_env.py [--stage 2] [--steps 300] [--sizes 16 64 128]
[--compare-awake]``.
For each batch size N it times ``CatchEnv.step`` (hover actions, all agents on) and then,
in the same process and on the same scene, a loop that only calls ``stepSimulation``. In
the bare loop gravity is switched off so the drones float where ``step`` left them (the
same bodies, shapes, motors and contacts, with no thrust to apply), instead of falling onto
the arms and adding contacts the real loop does not have. It prints both rates and their
ratio (env time / bare time: 1.0 would be a free environment).

It also splits the env step's time into the parts a reader can act on: ``sim`` is the
env's own ``stepSimulation`` call (dearer than the bare one, because the arms are re-posed
and the drones fly), ``api`` is the same per-env PyBullet calls the env makes each step,
timed alone (re-pose every arm, read every drone's pose and velocity, apply every drone's
force and torque, and in stage 3 move every deck), and ``numpy`` is the rest: the wind, the
sea, the kinematics, the rewards and the observations. Each is given in units of the bare
step, so ``sim + api + numpy`` is the ratio.

The arms may sleep (``catch_env``'s docstring): they fall asleep after about 2 s at rest, so
the timed steps follow a warm-up of 150 steps, as in training, where the envs run on. With
``--compare-awake`` it times ``CatchEnv.step`` again, in the same run, with sleeping
switched off for every arm (``CatchEnv.keep_arms_awake``), and prints the ratio of the
two step times.
"""

import argparse
import os
import sys
import time

import numpy as np
import pybullet as p

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import catch_env as ce  # noqa: E402

WARMUP_STEPS = 150  # 3 s: longer than an arm's 2 s to fall asleep


def make_env(num_envs, stage, method, arms_awake=False):
    """A CatchEnv run on for ``WARMUP_STEPS`` hover steps, and its 16 hover actions."""
    env = ce.CatchEnv(num_envs, stage=stage, method=method, seed=0)
    if arms_awake:
        env.keep_arms_awake()
    env.reset()
    rng = np.random.default_rng(0)
    actions = [{k: rng.uniform(-0.05, 0.05, (num_envs, d)) for k, d in ce.ACT_DIMS.items()}
               for _ in range(16)]
    for k in range(WARMUP_STEPS):
        env.step(actions[k % 16])
    return env, actions


def time_steps(env, actions, steps):
    """Seconds for ``steps`` calls of ``env.step``."""
    t0 = time.perf_counter()
    for k in range(steps):
        env.step(actions[k % 16])
    return time.perf_counter() - t0


def awake_over_asleep(num_envs, stage, steps, method):
    """Env step time with every arm kept awake over that with sleeping arms, same process."""
    times = []
    for awake in (True, False):
        env, actions = make_env(num_envs, stage, method, arms_awake=awake)
        times.append(time_steps(env, actions, steps))
        env.close()
    return times[0] / times[1]


def bench(num_envs, stage, steps, method):
    env, actions = make_env(num_envs, stage, method)
    step_simulation, t_sim = p.stepSimulation, [0.0]

    def timed_step_simulation(**kwargs):  # the env's own physics step, timed inside env.step
        t = time.perf_counter()
        step_simulation(**kwargs)
        t_sim[0] += time.perf_counter() - t

    p.stepSimulation = timed_step_simulation
    try:
        t_env = time_steps(env, actions, steps)
    finally:
        p.stepSimulation = step_simulation
    t_api = api_calls(env, steps)
    p.setGravity(0, 0, 0, physicsClientId=env.client)
    t0 = time.perf_counter()
    for _ in range(steps):
        p.stepSimulation(physicsClientId=env.client)
    t_bare = time.perf_counter() - t0
    env.close()
    return {"env": num_envs * steps / t_env, "bare": num_envs * steps / t_bare, "ratio": t_env / t_bare,
            "sim": t_sim[0] / t_bare, "api": t_api / t_bare, "numpy": (t_env - t_sim[0] - t_api) / t_bare}


def api_calls(env, steps):
    """Seconds for ``steps`` rounds of the per-env PyBullet calls that one ``env.step`` makes,
    with the env's current state as arguments (the poses do not change: only the calls count)."""
    c, n = env.client, env.num_envs
    pose = env.q[:, :, None].tolist()
    zero = [[0.0]] * 6
    origins = env.origins.tolist()
    moving_arm, moving_deck = not env.stage_cfg.arm_frozen, env.stage_cfg.ocean
    t0 = time.perf_counter()
    for _ in range(steps):
        for i in range(n):
            d = env.drone_ids[i]
            p.applyExternalForce(d, -1, [0.0, 0.0, 0.0], origins[i], p.WORLD_FRAME, physicsClientId=c)
            p.applyExternalTorque(d, -1, [0.0, 0.0, 0.0], p.WORLD_FRAME, physicsClientId=c)
            if moving_arm:
                p.resetJointStatesMultiDof(env.arm_ids[i], range(6), pose[i], zero, physicsClientId=c)
            if moving_deck:
                p.resetBasePositionAndOrientation(env.arm_ids[i], origins[i], [0, 0, 0, 1], physicsClientId=c)
            p.getBasePositionAndOrientation(d, physicsClientId=c)
            p.getBaseVelocity(d, physicsClientId=c)
    return time.perf_counter() - t0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stage", type=int, default=2, help="curriculum stage 0-3 (3 adds deck motion)")
    parser.add_argument("--method", default="harl-ac", choices=ce.METHODS, help="wind model")
    parser.add_argument("--steps", type=int, default=300, help="timed control steps per size")
    parser.add_argument("--sizes", type=int, nargs="+", default=[16, 64, 128], help="batch sizes N")
    parser.add_argument("--compare-awake", action="store_true",
                        help="also time the env step with every arm kept awake, and print awake / asleep")
    args = parser.parse_args()
    print(f"stage {args.stage}, method {args.method}, {args.steps} steps per size, "
          f"dt {ce.CONTROL_DT_S} s x {ce.PHYSICS_SUBSTEPS} substep(s)")
    print(f"{'N':>5} {'env steps/s':>12} {'bare steps/s':>13} {'ratio':>6}   = {'sim':>5} + {'api':>5} + {'numpy':>5}")
    for n in args.sizes:
        r = bench(n, args.stage, args.steps, args.method)
        print(f"{n:>5} {r['env']:>12,.0f} {r['bare']:>13,.0f} {r['ratio']:>6.2f}   = "
              f"{r['sim']:>5.2f} + {r['api']:>5.2f} + {r['numpy']:>5.2f}")
    if args.compare_awake:
        print("env step with every arm kept awake, over the step with sleeping arms:")
        for n in args.sizes:
            print(f"{n:>5} {awake_over_asleep(n, args.stage, args.steps, args.method):>6.2f}x")


if __name__ == "__main__":
    main()
