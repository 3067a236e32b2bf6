"""Benchmark: how long the command line takes to answer ``--help`` and a misused flag.

Run by hand: ``python bench/bench_cli.py [--runs 5] [--no-heavy]`` (``--runs 1 --no-heavy``: a
check in seconds that it runs).
Each command runs ``--runs`` times as a fresh process from the repository root, and the
median wall time is printed beside two yardsticks measured in the same run, interleaved
with the commands so that a drift of the machine's load moves all of them: a bare
``python -c pass`` (the floor: the interpreter's own start), and the imports every command
paid before the command line imported its heavy modules inside the subcommands (torch,
PyBullet, matplotlib: ``HEAVY``). The last column is each command's time over the heavy
imports': below 1, what the light start saves.

Every subcommand's ``--help`` loads none of them (``tests/test_repository.py`` checks it).
"""

import argparse
import os
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HEAVY = "import openmp, torch, pybullet, matplotlib.pyplot"
COMMANDS = (["--help"], ["train", "--help"], ["eval", "--help"], ["sweep", "--help"], ["play", "--help"],
            ["figures", "--help"], ["attack", "--help"], ["reproduce", "--help"], ["train", "--num-envs", "0"],
            ["eval", "x", "--sea-states", "6"])


def wall(argv):
    """Seconds from start to exit of one process from the repository root (its output dropped)."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, *argv], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="processes per command (the median is printed)")
    parser.add_argument("--no-heavy", action="store_true", help="leave out the heavy imports' yardstick (seconds "
                        "each) and its column")
    args = parser.parse_args()
    yardsticks = {"(bare python)": ["-c", "pass"], **({} if args.no_heavy else {"(heavy imports)": ["-c", HEAVY]})}
    times = {**{k: [] for k in yardsticks}, **{" ".join(c): [] for c in COMMANDS}}
    if not args.no_heavy:
        wall(yardsticks["(heavy imports)"])  # warm the file cache
    for _ in range(args.runs):
        for k, argv in yardsticks.items():
            times[k].append(wall(argv))
        for c in COMMANDS:
            times[" ".join(c)].append(wall(["harlac.py", *c]))
    med = {k: statistics.median(v) for k, v in times.items()}
    heavy = med.get("(heavy imports)")
    print(f"median of {args.runs} fresh processes each, from {ROOT}")
    print(f"{'command':<36} {'wall s':>7}" + ("" if heavy is None else f" {'/ heavy imports':>16}"))
    for k, t in med.items():
        label = k if k.startswith("(") else f"harlac.py {k}"
        print(f"{label:<36} {t:>7.2f}" + ("" if heavy is None else f" {t / heavy:>16.2f}"))


if __name__ == "__main__":
    main()
