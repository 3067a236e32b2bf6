"""Stage-3 training of the critic-clock runs beside the same seeds without the clock.

Run from the repo root: ``python -m experiments.critic_clock``. For each run
folder: its stage transitions, and over each 5 M-step span of stage 3 the mean success of
the 512-episode windows, the median sigma and the share of iterations at sigma's cap (7);
then the last window's success / crash / timeout. With ``--markdown`` it prints RESULTS.md's
table instead: each clock run's eval success per sea state and last training window,
beside the same seed's run with the paper's critics.
"""

import os

import numpy as np

from experiments import ROOT, parser
from runs import read_csv

CLOCK, PAPER = "results/experiments/critic-clock", "results/experiments/paper-critics"  # the runs with and without the clock
PAIRS = tuple((f"{label} seed {seed}", f"{name}-seed{seed}")  # the same seed in both folders
              for label, name, seeds in (("HARL-AC", "harl-ac", 4), ("DR", "dr", 4), ("Baseline SS4", "baseline-ss4", 1))
              for seed in range(seeds))
RUNS = {  # label -> run folder, for the stage-3 spans: seed 0's variants, then every pair
    "HARL-AC seed 0, 26-D, no clock (goal-velocity)": "results/experiments/goal-velocity/harl-ac-seed0",
    "HARL-AC seed 0, 26-D, clock": f"{CLOCK}/harl-ac-seed0-ee-velocity",
    "HARL-AC seed 0, clock, sleeping arms": "results/experiments/sleeping-arms/harl-ac-seed0",
    **{k: v for label, name in PAIRS
       for k, v in ((f"{label}, no clock ({PAPER}/{name})", f"{PAPER}/{name}"), (f"{label}, clock", f"{CLOCK}/{name}"))},
}
SPANS = ((0, 5e6), (5e6, 10e6), (10e6, 15e6), (15e6, 20e6))
SEA_STATES = (0, 4, 5, 7, 8, 10)


def markdown():
    print("| run | critics | sea state 0 | 4 | 5 | 7 | 8 | 10 | training, last 512 episodes S / C / T | wall time |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for label, name in PAIRS:
        for critics, folder in (("+ clock", f"{CLOCK}/{name}"), ("paper", f"{PAPER}/{name}")):
            path = os.path.join(ROOT, folder)
            if not os.path.exists(os.path.join(path, "eval.csv")):
                print(f"| {label} | {critics} | not trained and evaluated yet | | | | | | | |")
                continue
            success = {int(r["sea_state"]): 100 * float(r["success"]) for r in read_csv(os.path.join(path, "eval.csv"))}
            last = read_csv(os.path.join(path, "progress.csv"))[-1]
            rates = " / ".join(f"{100 * float(last[k]):.1f}" for k in ("success", "crash", "timeout"))
            print(f"| {label} | {critics} | {' | '.join(f'{success[s]:.1f}' for s in SEA_STATES)} | {rates}% "
                  f"(stage {last['stage']}, sigma {float(last['sigma']):.2f}) | {float(last['wall_s']) / 60:.1f} min |")


def main():
    for label, run in RUNS.items():
        path = os.path.join(ROOT, run)
        if not os.path.exists(os.path.join(path, "progress.csv")):
            continue
        rows = read_csv(os.path.join(path, "progress.csv"))
        moves = ", ".join(f"{r['from_stage']}->{r['to_stage']} {int(r['env_step']) / 1e6:.2f} M"
                          for r in read_csv(os.path.join(path, "transitions.csv")))
        last = rows[-1]
        print(f"{label}: {int(last['env_step']) / 1e6:.2f} M steps, {float(last['wall_s']) / 60:.1f} min; {moves}")
        for lo, hi in SPANS:
            span = [r for r in rows if int(r["stage"]) == 3 and lo < int(r["env_step"]) <= hi]
            if span:
                s = np.array([float(r["success"]) for r in span])
                sigma = np.array([float(r["sigma"]) for r in span])
                print(f"    stage 3, {lo / 1e6:.0f}-{hi / 1e6:.0f} M: {len(span)} iterations, success mean "
                      f"{100 * s.mean():.1f}% (max {100 * s.max():.1f}), sigma median {np.median(sigma):.2f}, "
                      f"at the cap {100 * np.mean(sigma >= 7.0 - 1e-9):.0f}%")
        print(f"    last 512 episodes: {100 * float(last['success']):.1f} / {100 * float(last['crash']):.1f} / "
              f"{100 * float(last['timeout']):.1f}% in stage {last['stage']} at sigma {float(last['sigma']):.2f}")


if __name__ == "__main__":
    cli = parser(__spec__.name, __doc__)
    cli.add_argument("--markdown", action="store_true", help="print the Markdown table of RESULTS.md instead")
    markdown() if cli.parse_args().markdown else main()
