"""Benchmark: a training iteration with another wind learner against the paper's single wind agent's, side by side.

Run by hand: ``python bench/bench_wind_learner.py [--wind-happo members=3] [--stage 3]
[--iterations 4] [--repeats 5]`` (``--num-envs 4 --rollout-steps 32 --iterations 1 --repeats 1``:
a check in seconds that it runs, whose figures mean little).

It builds two harl-ac training runs of the default config (``TrainConfig()``) in the same
process, the reference with the paper's single wind agent (``wind_happo={}``: members=1), the
other with Team B's settings given by ``--wind-happo KEY=VALUE`` (as ``harlac.py train --wind-happo``),
puts both in the same stage and times whole iterations (rollout with sampled actions, GAE,
HAPPO update of every team that learns there), alternating the two runs round by round so that
the machine's load falls on both alike. It prints each run's median seconds per iteration and
their ratio. The env steps of a run are fixed (``--total-steps``) and stages 0-1 train no wind,
so the ratio in stages 2-3 bounds the ratio of the two runs' wall time.
"""

import argparse
import dataclasses
import os
import statistics
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import openmp  # noqa: E402, F401  (before torch: OpenMP's threads wait passively, as in `train`)

import config  # noqa: E402
import flags  # noqa: E402
import train  # noqa: E402

REFERENCE = "members=1 (the paper's)"


def make_trainer(stage, wind_happo, num_envs, rollout_steps):
    cfg = config.TrainConfig(method="harl-ac", out=tempfile.mkdtemp(), wind_happo=wind_happo, num_envs=num_envs,
                             rollout_steps=rollout_steps)
    trainer = train.Trainer(cfg)
    trainer.stage = stage
    return trainer, trainer.env.set_stage(stage)


def iterations(trainer, obs, n):
    """Seconds for ``n`` whole iterations; returns (seconds, obs)."""
    t0 = time.perf_counter()
    for _ in range(n):
        batch, _, obs = trainer.rollout(obs)
        trainer.update(batch)
    return time.perf_counter() - t0, obs


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--wind-happo", nargs="+", default=["members=3"], metavar="KEY=VALUE",
                        help="Team B's settings of the run held against the single agent (default members=3; "
                        "today's harl-ac: members=3 crowding_coef=1.0)")
    parser.add_argument("--stage", type=int, default=3, choices=(2, 3), help="curriculum stage (a stage with the wind learning)")
    parser.add_argument("--iterations", type=int, default=4, help="iterations per run per round")
    parser.add_argument("--repeats", type=int, default=5, help="rounds")
    parser.add_argument("--num-envs", type=int, default=config.TrainConfig.num_envs,
                        help=f"scenes of each run (default {config.TrainConfig.num_envs}, the default config's)")
    parser.add_argument("--rollout-steps", type=int, default=config.TrainConfig.rollout_steps,
                        help=f"control steps per env per iteration (default {config.TrainConfig.rollout_steps}, the "
                             "default config's; at least the wind's decision steps)")
    args = parser.parse_args()
    try:
        wind_happo = dict(flags.key_value(kv) for kv in args.wind_happo)
        config.team_happo(dataclasses.replace(config.TrainConfig(), wind_happo=wind_happo), "B")
    except (ValueError, TypeError, argparse.ArgumentTypeError) as e:
        parser.error(f"argument --wind-happo: {e}")
    size = (args.num_envs, args.rollout_steps)
    runs = {REFERENCE: make_trainer(args.stage, {}, *size),
            " ".join(args.wind_happo): make_trainer(args.stage, wind_happo, *size)}
    obs = {}
    for name, (trainer, o) in runs.items():
        _, obs[name] = iterations(trainer, o, 1)  # warm-up
    times = {name: [] for name in runs}
    for _ in range(args.repeats):
        for name, (trainer, _) in runs.items():
            t, obs[name] = iterations(trainer, obs[name], args.iterations)
            times[name].append(t / args.iterations)
    for trainer, _ in runs.values():
        trainer.env.close()
    base = statistics.median(times[REFERENCE])
    print(f"stage {args.stage}, {args.iterations} iterations x {args.repeats} rounds, alternating; "
          f"{runs[REFERENCE][0].cfg.steps_per_iter:,} env steps an iteration")
    for name, t in times.items():
        med = statistics.median(t)
        print(f"  {name:<24} {med:6.3f} s/iteration (range {min(t):.3f}-{max(t):.3f})   ratio to members=1 {med / base:.3f}")


if __name__ == "__main__":
    main()
