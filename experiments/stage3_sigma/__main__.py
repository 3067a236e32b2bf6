"""How long does HARL-AC's Team A train in gentler turbulence than DR's in stage 3?

Run from the repo root: ``python -m experiments.stage3_sigma [RESULTS]``. In stage 3 DR holds
Table 1's sigma of 7 m/s; HARL-AC's bidirectional rule (Sec. 3.5, ``curriculum.sigma_update``)
lowers it, down to its floor of 3.5, while the adversary wins more than about 30% of the
episodes, and raises it back to the cap as Team A learns. For each ``<method>-seed<k>`` run
folder of RESULTS (default ``results``) with a progress.csv it prints, from the rows of stage
3 (one per iteration, sigma as in force after it): the step of the stage's first row, the last
step at which sigma was below the cap, the share of the stage's iterations below it, and the
mean sigma over the stage's iterations; of every method whose sigma the bidirectional rule
moves (HARL-AC and the 2 x 2 ablation's ``dr-bidirectional-sigma``; under the fixed rule sigma
is 7 throughout the stage), for the runs trained and evaluated (``summary.complete_runs``).
Reads only; writes nothing.
"""

import os

from experiments import parser
from constants import SEA_STATE_SIGMA
from runs import read_csv
from summary import complete_runs
from task import VARIANTS, variant_parts

METHODS, SEEDS = tuple(v for v in VARIANTS if variant_parts(v)[1] == "bidirectional"), 5
STAGE = 3
CAP = 7.0  # Table 1: stage 3's sigma, DR's throughout the stage and the bidirectional rule's cap


def stage_rows(rows, stage=STAGE):
    """[(env step, sigma)] of a run's progress.csv rows played in ``stage``, one per iteration."""
    return [(int(r["env_step"]), float(r["sigma"])) for r in rows if int(r["stage"]) == stage]


def stage_sigma(rows, stage=STAGE, cap=CAP):
    """(first step of the stage, last step with sigma < cap or None, share of the stage's
    iterations with sigma < cap, mean sigma over them) from a run's progress.csv rows."""
    inside = stage_rows(rows, stage)
    below = [step for step, sigma in inside if sigma < cap]
    return (inside[0][0], max(below) if below else None, len(below) / len(inside),
            sum(sigma for _, sigma in inside) / len(inside))


def main(results="results"):
    print("| run | stage 3 from (M) | sigma below 7 until (M) | iterations below 7 | mean sigma |")
    print("|---|---|---|---|---|")
    for m in METHODS:
        for run in complete_runs(results, m, SEEDS, tuple(SEA_STATE_SIGMA))[0]:
            first, last_below, share, mean = stage_sigma(read_csv(os.path.join(run, "progress.csv")))
            until = "-" if last_below is None else f"{last_below / 1e6:.2f}"
            print(f"| {m} seed {run.rsplit('seed', 1)[1]} | {first / 1e6:.2f} | {until} | {100 * share:.0f}% | {mean:.2f} |")


if __name__ == "__main__":
    cli = parser(__spec__.name, __doc__)
    cli.add_argument("results", nargs="?", default="results", help="folder of the run folders (default results)")
    main(cli.parse_args().results)
