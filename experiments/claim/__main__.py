"""Is HARL-AC ahead of DR out of distribution, across the robustness map, and against the attacks?

Run from the repo root, after ``python harlac.py reproduce``: ``python -m experiments.claim
[--results DIR] [--a [FOLDER:]METHOD] [--b [FOLDER:]METHOD]``. The paper's claim (Sec. 5.2) is
that HARL-AC keeps more success than DR beyond the training distribution. This compares the
two methods' runs (every finished ``<method>-seed<k>`` folder under DIR; ``--a`` and ``--b``
name other sides, each a method's runs in a folder of run folders, by default DIR's harl-ac
and dr) three ways, each as the difference of the means over
seeds, A - B (HARL-AC - DR), with its 95% percentile-bootstrap interval over seeds
(``summary.bootstrap_difference_ci``) and the exact permutation p-value of the difference
(``summary.permutation_p``), which does not under-cover with few seeds as the interval does:

1. the paper's protocol: eval success per sea state (sigma alone rises; V_max 13 m/s),
   beside the paper's numbers;
2. the robustness map: success at every sigma x V_max of the runs' own sweep.csv (which
   ``reproduce`` merges into DIR/sweep.csv);
3. the attack: Team A's success against each wind of the runs' ``attack.csv``, where it covers
   what ``reproduce`` asks of it (``attack_rows.final_attack_rows``: the final checkpoint at sigma 7,
   every wind), a table per wind model the winds were played under (the kit's first; the
   gusting model's rows come from ``python -m experiments.gust_attacks --play``).

Prints the three as Markdown tables (the robustness map as a sigma x V_max grid of the
differences) and writes every row to ``DIR/experiments/claim/claim.csv`` (under
``results/`` by default; ``claim-<A>-vs-<B>.csv`` for other sides): comparison, key, n and
mean of each side, the difference, its interval and its p-value. A difference whose interval
excludes 0 is marked.
"""

import math
import os

from adversary import REPORTED_WINDS
from attack_rows import KIT_MODEL
from constants import SEA_STATE_SIGMA
from experiments import data_dir, parser
from heldout_winds import FAMILIES, condition_label
from reproduce import ATTACK_SIGMA
from runs import write_csv
from summary import PAPER_EVAL_SUCCESS, bootstrap_difference_ci, complete_runs, permutation_p, run_outcomes

A, B = "harl-ac", "dr"  # the default sides' methods
METHOD_LABELS = {"harl-ac": "HARL-AC", "dr": "DR", "baseline-ss4": "Baseline SS4",
                 "harl-ac-fixed-sigma": "learned wind, fixed sigma", "dr-bidirectional-sigma": "DR wind, bidirectional sigma",
                 "harl-ac-gust": "HARL-AC gusting", "harl-ac-gust-corners": "HARL-AC gusting, 8 on corners"}
SEA_STATES = tuple(SEA_STATE_SIGMA)  # 0, 4, 5, 7, 8, 10
KEYS = ("comparison", "key", "n_a", "mean_a", "n_b", "mean_b", "difference", "ci_low", "ci_high", "p_permutation")


def side(text, results="results"):
    """A side of the comparison, ``[FOLDER:]METHOD``: (folder of run folders, method, label);
    FOLDER defaults to ``results``, and a side in another folder is labelled by it."""
    folder, _, method = text.rpartition(":")
    if method not in METHOD_LABELS:
        raise ValueError(f"{text!r}: METHOD must be one of {', '.join(METHOD_LABELS)}")
    folder = folder or results
    same = os.path.normpath(folder) == os.path.normpath(results)
    return folder, method, METHOD_LABELS[method] + ("" if same else f" ({os.path.basename(os.path.normpath(folder))})")


def outcomes_of(s):
    """``summary.run_outcomes`` of each of the side's trained and evaluated run folders
    (``summary.complete_runs``, seeds 0-4)."""
    return [run_outcomes(r, ATTACK_SIGMA) for r in complete_runs(s[0], s[1], 5, SEA_STATES)[0]]


def values(outcomes, key):
    """A value per run: ``key``'s success in each run's outcomes that measured it."""
    return [o[key] for o in outcomes if key in o]


def compare(comparison, key, a, b):
    """One row: side A's values ``a`` against side B's ``b`` (a value per run)."""
    d, lo, hi = bootstrap_difference_ci(a, b)
    mean = lambda x: sum(x) / len(x) if x else math.nan  # noqa: E731
    return {"comparison": comparison, "key": key, "n_a": len(a), "mean_a": mean(a), "n_b": len(b),
            "mean_b": mean(b), "difference": d, "ci_low": lo, "ci_high": hi, "p_permutation": permutation_p(a, b)}


def eval_rows(per):
    """The paper's protocol: a row per sea state; ``per`` is ``outcomes_of`` of each side."""
    return [compare("sea state", str(k), *[values(p, ("sea state", k)) for p in per]) for k in SEA_STATES]


def sweep_rows(per):
    """The robustness map: a row per sigma x V_max that either side swept."""
    cells = [{k[1:] for o in p for k in o if k[0] == "sweep"} for p in per]
    if not cells[0] or not cells[1]:
        print("no sweep.csv in the runs of both sides (`python harlac.py sweep RUN`): no robustness comparison")
        return []
    return [compare("sigma x V_max", f"{s:g} x {v:g}", *[values(p, ("sweep", s, v)) for p in per])
            for s, v in sorted(cells[0] | cells[1])]


def heldout_rows(per):
    """The held-out winds (``python -m experiments.heldout``): a row per wind x condition of the
    runs' heldout.csv that either side played, in the battery's order."""
    keys = {k for p in per for o in p for k in o if k[0] == "heldout"}
    order = lambda k: (list(FAMILIES).index(k[1]) if k[1] in FAMILIES else len(FAMILIES), *k[1:])  # noqa: E731
    return [compare("held-out wind", condition_label(*k[1:]), *[values(p, k) for p in per]) for k in sorted(keys, key=order)]


def model_label(model):
    """A wind model's words in the claim: "" for the kit's, else its tau_mean and a_max."""
    return "" if model == KIT_MODEL else f"tau_mean {model[0]:g} s, a_max {model[1]:g} m/s^2"


def attack_rows(per):
    """The attack: a row per wind model and wind both sides played (but the run's own learned
    wind), the kit's wind model first; comparison "attack" under the kit's, "attack, <model>"
    under another."""
    keys = set.intersection(*({k[1:] for o in p for k in o if k[0] == "attack"} for p in per))
    models = sorted({m for m, _ in keys}, key=lambda m: (m != KIT_MODEL, m))
    return [compare(", ".join(filter(None, ("attack", model_label(m)))), w, *[values(p, ("attack", m, w)) for p in per])
            for m in models for w in REPORTED_WINDS if w != "learned" and (m, w) in keys]


def cell(r):
    pct = lambda v: f"{100 * v:+.1f}" if math.isfinite(v) else "-"  # noqa: E731
    text = pct(r["difference"]) + (f" [{pct(r['ci_low'])}, {pct(r['ci_high'])}]" if math.isfinite(r["ci_low"]) else "")
    excludes = math.isfinite(r["ci_low"]) and (r["ci_low"] > 0 or r["ci_high"] < 0)
    return f"**{text}**" if excludes else text


def table(rows, first, paper=(), labels=("HARL-AC", "DR")):
    """A Markdown table of comparison rows; ``paper``: the sides' methods whose paper numbers to
    add (one column of the method's where both sides are one method; "-" where it gives none).
    The ablation's cells are not in the paper, so they have no column."""
    la, lb = labels
    paper = tuple(dict.fromkeys(paper))  # one method once
    head = f"| {first} | {la} (runs) | {lb} (runs) | {la} - {lb} [95% CI] | p |" + (
        " paper: " + " / ".join(METHOD_LABELS[m] for m in paper) + " |" if paper else "")
    lines = [head, "|---" * (6 if paper else 5) + "|"]
    for r in rows:
        p = f"{r['p_permutation']:.3f}" if math.isfinite(r["p_permutation"]) else "-"
        line = (f"| {r['key']} | {100 * r['mean_a']:.1f} ({r['n_a']}) | {100 * r['mean_b']:.1f} "
                f"({r['n_b']}) | {cell(r)} | {p} |")
        if paper:
            theirs = [PAPER_EVAL_SUCCESS.get(m, {}).get(int(r["key"])) for m in paper]
            line += " " + " / ".join("-" if v is None else f"{v}" for v in theirs) + " |"
        lines.append(line)
    return "\n".join(lines)


def grid(rows, labels=("HARL-AC", "DR")):
    """The robustness rows as a sigma x V_max grid of A - B [95% CI] (rows: sigma)."""
    key = lambda r: tuple(float(x) for x in r["key"].split(" x "))  # noqa: E731
    sigmas = sorted({key(r)[0] for r in rows})
    v_maxes = sorted({key(r)[1] for r in rows})
    at = {key(r): r for r in rows}
    lines = ["| sigma \\ V_max (m/s) | " + " | ".join(f"{v:g}" for v in v_maxes) + " |", "|---" * (len(v_maxes) + 1) + "|"]
    for s in sigmas:
        lines.append(f"| {s:g} | " + " | ".join(cell(at[(s, v)]) if (s, v) in at else "" for v in v_maxes) + " |")
    n = {(r["n_a"], r["n_b"]) for r in rows}
    return "\n".join(lines) + f"\n\n{labels[0]} - {labels[1]}, success in points; runs ({labels[0]}, {labels[1]}): " + \
        ", ".join(f"{a}, {b}" for a, b in sorted(n)) + "."


def slug(label):
    return "".join(c if c.isalnum() else "-" for c in label.lower()).strip("-").replace("--", "-")


def csv_path(results, a, b):
    """Where the rows of sides ``a`` and ``b`` (``side``'s) go: claim.csv for the defaults,
    else claim-<A>-vs-<B>.csv, under DIR/experiments/claim/."""
    name = "claim.csv" if (a[:2], b[:2]) == ((results, A), (results, B)) else f"claim-{slug(a[2])}-vs-{slug(b[2])}.csv"
    return os.path.join(data_dir("claim", results), name)


def main(results="results", a=None, b=None):
    a, b = side(a or A, results), side(b or B, results)
    labels = (a[2], b[2])
    per = [outcomes_of(a), outcomes_of(b)]
    ev = eval_rows(per)
    empty = [f"{s[1]} in {s[0]}" for s, n in ((a, "n_a"), (b, "n_b")) if not any(r[n] for r in ev)]
    if empty:
        raise SystemExit(f"no evaluated runs of {' or '.join(empty)} (`python harlac.py reproduce` makes them)")
    sw, at = sweep_rows(per), attack_rows(per)
    print("Success in %, mean over seeds; the difference's 95% interval is a percentile bootstrap over "
          "seeds, in bold where it excludes 0 (with few seeds it is too narrow: with 2 a method it spans "
          "little more than the runs themselves); p: the exact two-sided permutation p-value of the "
          "difference (summary.permutation_p; its floor is 2 / C(n_a + n_b, n_a), 0.008 for 5 runs against 5).\n")
    print(table(ev, "sea state", paper=[m for m in (a[1], b[1]) if m in PAPER_EVAL_SUCCESS], labels=labels))
    if sw:
        print("\n" + grid(sw, labels))
        ahead = sum(r["ci_low"] > 0 for r in sw)
        behind = sum(r["ci_high"] < 0 for r in sw)
        p_low = sum(r["p_permutation"] < 0.05 for r in sw)
        print(f"\nOf {len(sw)} cells: {labels[0]} ahead (interval above 0) in {ahead}, behind in {behind}; "
              f"p < 0.05 in {p_low}.")
    for comparison in dict.fromkeys(r["comparison"] for r in at):
        model = comparison.partition(", ")[2]
        print("\n" + table([r for r in at if r["comparison"] == comparison],
                           f"wind (attack, sigma 7{', ' + model if model else ''})", labels=labels))
    path = csv_path(results, a, b)
    write_csv(path, KEYS, ev + sw + at)
    print(f"\nwrote {os.path.relpath(path)}")


if __name__ == "__main__":
    cli = parser(__spec__.name, __doc__)
    cli.add_argument("--results", default="results", help="folder of the run folders (default results)")
    cli.add_argument("--a", metavar="[FOLDER:]METHOD", help=f"side A (default {A} in --results)")
    cli.add_argument("--b", metavar="[FOLDER:]METHOD", help=f"side B (default {B} in --results)")
    args = cli.parse_args()
    try:
        main(args.results, args.a, args.b)
    except ValueError as e:
        cli.error(f"argument --a/--b: {e}")
