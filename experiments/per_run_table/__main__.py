"""RESULTS.md's per-run table of the reproduction: one row per run folder under results/.

Run from the repo root: ``python -m experiments.per_run_table [RESULTS]``. For each
<method>-seed<k> folder with an eval.csv: eval success per sea state, where training ended
(stage, sigma, success / crash / timeout of its last 512 episodes), its wall time by the
run's own clock and, where it was attacked (attack.csv), Team A's success against the zero
wind action, the better of the two scripted pushes and the fresh wind agent. Runs whose
``wall_s`` restarts at a resume (those resumed by a version of ``train`` that did not carry
the clock on) have their segments added up here.
"""

import os

from experiments import parser  # first: it sets OpenMP's wait policy before torch loads
from attack_rows import final_attack_rows  # noqa: I001
from runs import read_csv as read

from task import VARIANTS as METHODS  # noqa: E402  (the 2 x 2 ablation's cells included)

SEEDS = range(5)


def wall_minutes(rows):
    """Training wall time in minutes: the sum of the clock's segments (a drop starts one)."""
    w = [float(r["wall_s"]) for r in rows]
    return (sum(w[i - 1] for i in range(1, len(w)) if w[i] < w[i - 1]) + w[-1]) / 60


def main(results="results"):
    print("| run | success at sea states " + " / ".join(r["sea_state"] for r in read(
        os.path.join(results, "harl-ac-seed0", "eval.csv"))) + " | training end: stage, sigma, last 512 "
          "S / C / T | wall time | attack: zero / best scripted / fresh |")
    print("|---|---|---|---|---|")
    for m in METHODS:
        for s in SEEDS:
            run = os.path.join(results, f"{m}-seed{s}")
            if not os.path.exists(os.path.join(run, "eval.csv")):
                continue
            rows = read(os.path.join(run, "progress.csv"))
            last = rows[-1]
            succ = " / ".join(f"{100 * float(e['success']):.1f}" for e in read(os.path.join(run, "eval.csv")))
            end = (f"{last['stage']}, {float(last['sigma']):.2f}, "
                   + " / ".join(f"{100 * float(last[k]):.0f}" for k in ("success", "crash", "timeout")))
            print(f"| {m} seed {s} | {succ} | {end} | {wall_minutes(rows):.1f} min | {attack_cell(run)} |")


def attack_cell(run):
    """zero / min(push-away, push-along-velocity) / fresh success in %, or "-" without attack.csv."""
    if not os.path.exists(os.path.join(run, "attack.csv")):
        return "-"
    # the final checkpoint's rows at sigma 7, as the summary counts them (not a snapshot's)
    got = {r["wind"]: 100 * float(r["success"]) for r in final_attack_rows(run, 7.0)}
    best = min(got.get("push-away", float("nan")), got.get("push-along-velocity", float("nan")))
    return " / ".join(f"{v:.1f}" for v in (got.get("zero", float("nan")), best, got.get("fresh", float("nan"))))


if __name__ == "__main__":
    cli = parser(__spec__.name, __doc__)
    cli.add_argument("results", nargs="?", default="results", help="folder of the run folders (default results)")
    main(cli.parse_args().results)
