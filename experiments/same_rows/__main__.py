"""Does the code write the same first 40 progress rows as the reference run, on this machine?

Run from the repo root: ``python -m experiments.same_rows [--method M] [--reference CSV]``.
Trains ``python harlac.py train --method M --total-steps 327680`` (the default config of the
method, harl-ac unless given, seed 0: 40 iterations of 64 x 128 steps) into a temporary folder
and compares its progress.csv with ``results/experiments/same-rows/reference-progress.csv``
(harl-ac) or ``reference-progress-<M>.csv`` (the same command's rows) in every column but the
timing ones. A reference value counts as equal when,
rounded to progress.csv's 6 significant digits, it is the value written now. What the kit
promises is the same rows for the same seed on the same machine: on another CPU the
floating-point sums differ in their last digits and the rows drift apart (docs/design.md,
section 2), so a mismatch there says nothing about the code. Prints each differing cell and
writes the verdict to ``results/experiments/same-rows/comparison.txt`` (``comparison-<M>.txt``).
A method's reference is made with ``python harlac.py train --method M --total-steps 327680
--update-threads 1 --out DIR`` (one update thread, as TrainConfig's default) and
DIR/progress.csv copied there.

The first 40 rows are stage 0, where no wind blows. ``--from-run RUN`` checks the stages the
wind acts in: it copies a committed run's folder (its final checkpoint, in stage 3), trains it
``FROM_RUN_ITERATIONS`` iterations further (``python harlac.py train --resume COPY
--total-steps <its steps + 10 x 8192>``, the optimisers' state restarted, as for any finished
run) and compares those rows with ``reference-progress-<RUN's name>-further.csv``, which is that
command's progress.csv rows written by the code the committed run was trained with.
"""

import math
import os
import platform
import shutil
import tempfile

from config import TrainConfig
from experiments import data_dir, parser
from runs import format_value, read_config, read_csv
from progress import TIMING_KEYS
from task import METHODS
from train import train

TOTAL_STEPS = 327_680  # 40 iterations of the default 64 envs x 128 steps
FROM_RUN_ITERATIONS = 10  # --from-run: iterations trained on from the run's final checkpoint
RUN_FILES = ("config.json", "checkpoint.pt", "progress.csv", "transitions.csv", "exposure.csv")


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


def rows_further(run_dir, iterations=FROM_RUN_ITERATIONS):
    """The progress rows of ``run_dir``'s run trained ``iterations`` iterations past its end, in a
    copy of its folder (the committed folder is left as it is)."""
    with tempfile.TemporaryDirectory() as out:
        for name in RUN_FILES:
            shutil.copy(os.path.join(run_dir, name), out)
        cfg = read_config(out)
        done = len(read_csv(os.path.join(out, "progress.csv")))
        cfg.out, cfg.total_steps = out, cfg.total_steps + iterations * cfg.steps_per_iter
        train(cfg, resume=True, progress=False)
        return read_csv(os.path.join(out, "progress.csv"))[done:]


def main():
    folder = data_dir("same-rows")
    cli = parser(__spec__.name, __doc__)
    cli.add_argument("--method", choices=METHODS, default="harl-ac", help="the method trained (default harl-ac)")
    cli.add_argument("--from-run", metavar="RUN", help=f"train a copy of committed run folder RUN "
                     f"{FROM_RUN_ITERATIONS} iterations past its end instead (the wind's stages); --method is "
                     "then the run's")
    cli.add_argument("--reference", help="progress.csv to compare with (default: the method's committed reference)")
    args = cli.parse_args()
    if args.from_run:
        if not all(os.path.exists(os.path.join(args.from_run, n)) for n in RUN_FILES):
            cli.error(f"--from-run: {args.from_run} lacks one of {', '.join(RUN_FILES)}: is it a finished run's folder?")
        suffix = f"-{os.path.basename(os.path.normpath(args.from_run))}-further"
    else:
        suffix = "" if args.method == "harl-ac" else f"-{args.method}"
    default_reference = os.path.join(folder, f"reference-progress{suffix}.csv")
    if not os.path.exists(args.reference or default_reference):
        cli.error(f"--reference: no file {args.reference or default_reference}")
    reference = read_csv(args.reference or default_reference)
    if args.from_run:
        rows = rows_further(args.from_run)
    else:
        with tempfile.TemporaryDirectory() as out:
            train(TrainConfig(method=args.method, total_steps=TOTAL_STEPS, out=out), progress=False)
            rows = read_csv(os.path.join(out, "progress.csv"))
    diffs = compare(reference, rows)
    for d in diffs[:20]:
        print("differs: iteration {} column {}: reference {} written {}".format(*d))
    verdict = (f"{len(rows)} rows x {len(rows[0]) - len(TIMING_KEYS)} non-timing columns: "
               + ("equal to the reference" if not diffs else f"{len(diffs)} cells differ")
               + f" (machine: {platform.machine()}, {platform.processor() or 'cpu'}; python {platform.python_version()})")
    print(verdict)
    with open(os.path.join(folder, f"comparison{suffix}.txt"), "w") as f:
        given = (f" --from-run {args.from_run}" if args.from_run else f" --method {args.method}" if suffix else "") \
            + (f" --reference {args.reference}" if args.reference else "")
        f.write(f"$ python -m experiments.same_rows{given}\n{verdict}\n")


if __name__ == "__main__":
    main()
