"""Does the code write the same first 40 progress rows as the reference run, on this machine?

Run from the repo root: ``python -m experiments.same_rows [--reference CSV]``. Trains
``python harlac.py train --total-steps 327680`` (the default config, seed 0: 40 iterations of
64 x 128 steps) into a temporary folder and compares its progress.csv with
``results/experiments/same-rows/reference-progress.csv`` (the same command's rows) in every
column but the timing ones. A reference value counts as equal when,
rounded to progress.csv's 6 significant digits, it is the value written now. What the kit
promises is the same rows for the same seed on the same machine: on another CPU the
floating-point sums differ in their last digits and the rows drift apart (docs/design.md,
section 2), so a mismatch there says nothing about the code. Prints each differing cell and
writes the verdict to ``results/experiments/same-rows/comparison.txt``.
"""

import math
import os
import platform
import tempfile

from config import TrainConfig
from experiments import data_dir, parser
from runs import format_value, read_csv
from progress import TIMING_KEYS
from train import train

TOTAL_STEPS = 327_680  # 40 iterations of the default 64 envs x 128 steps


def same(reference, written):
    """A reference cell and a written cell hold the same number (to 6 significant digits)."""
    if reference == written:
        return True
    try:
        ref, new = float(reference), float(written)
    except ValueError:
        return False
    if math.isnan(ref) or math.isnan(new):
        return math.isnan(ref) and math.isnan(new)
    return float(format_value(ref)) == new


def compare(reference_rows, rows):
    """The (iteration, column, reference, written) cells that differ, timing columns aside."""
    if len(reference_rows) != len(rows):
        return [("rows", "count", len(reference_rows), len(rows))]
    diffs = []
    for ref, new in zip(reference_rows, rows):
        for key in ref:
            if key not in TIMING_KEYS and not same(ref[key], new.get(key, "")):
                diffs.append((ref["iteration"], key, ref[key], new.get(key, "")))
    return diffs


def main():
    folder = data_dir("same-rows")
    cli = parser(__spec__.name, __doc__)
    cli.add_argument("--reference", default=os.path.join(folder, "reference-progress.csv"),
                        help="progress.csv to compare with (default: the committed reference)")
    args = cli.parse_args()
    reference = read_csv(args.reference)
    with tempfile.TemporaryDirectory() as out:
        train(TrainConfig(total_steps=TOTAL_STEPS, out=out), progress=False)
        rows = read_csv(os.path.join(out, "progress.csv"))
    diffs = compare(reference, rows)
    for d in diffs[:20]:
        print("differs: iteration {} column {}: reference {} written {}".format(*d))
    verdict = (f"{len(rows)} rows x {len(rows[0]) - len(TIMING_KEYS)} non-timing columns: "
               + ("equal to the reference" if not diffs else f"{len(diffs)} cells differ")
               + f" (machine: {platform.machine()}, {platform.processor() or 'cpu'}; python {platform.python_version()})")
    print(verdict)
    with open(os.path.join(folder, "comparison.txt"), "w") as f:
        given = "" if args.reference == cli.get_default("reference") else f" --reference {args.reference}"
        f.write(f"$ python -m experiments.same_rows{given}\n{verdict}\n")


if __name__ == "__main__":
    main()
