"""Does HARL-AC keep its place against DR and Baseline SS4 on winds no method trains on?

Run from the repo root, after the held-out winds' battery in the run folders (``python harlac.py
eval RUN_DIR --wind all``: gusts, a prevailing wind, the DR spectrum's slow and fast halves,
stronger winds; ``heldout.py``, DESIGN 8): ``python -m experiments.heldout [--results DIR]
[--figures DIR]``. The runs are every finished ``<method>-seed<k>`` folder under DIR that holds a
heldout.csv of the whole battery. On each held-out condition, with the evaluation's DR wind at the battery's sea
states (eval.csv) above them for reference, measured on the same runs:

1. HARL-AC (or ``--a METHOD``) against DR and against Baseline SS4 (or ``--b METHOD ...``): the difference of the means over runs, its 95%
   percentile-bootstrap interval and the exact permutation p-value (``experiments.claim``'s
   ``compare`` and ``table``, the rows of ``heldout_rows``);
2. with side A HARL-AC, the 2 x 2 of wind (learned, random) x sigma rule (bidirectional, fixed):
   the adversary's and the sigma rule's main effects and their interaction, with intervals and
   p-values (``experiments.ablation``'s ``effect_rows`` and ``effects_table``).

Each table ends with each family's mean over its conditions (a value per run). Prints the three
tables as Markdown, each comparison's count of conditions ahead and behind,
writes ``DIR/experiments/heldout/<a>-vs-<b>.csv`` (``harl-ac-vs-dr.csv``, ...) and ``effects.csv``,
and draws ``figures/heldout.png`` (``figures/heldout.py``: every method that played the battery).
"""

import os

import numpy as np

from experiments import data_dir, results_and_figures  # first: it sets OpenMP's wait policy before torch loads
from experiments.ablation.__main__ import CELLS, EFFECT_KEYS, effect_rows, effects_table  # noqa: I001
from experiments.claim.__main__ import KEYS, METHOD_LABELS, SEA_STATES, compare, heldout_rows, table, values
from figures.heldout import heldout_figure
from heldout_winds import BATTERY_SEA_STATES, EVAL_V_MAX, FAMILIES, condition_label, conditions
from reproduce import ATTACK_SIGMA
from runs import read_csv, write_csv
from summary import complete_runs, run_outcomes

A = "harl-ac"
AGAINST = ("dr", "baseline-ss4")
BATTERY = conditions()  # (wind, sea state, V_max) of the whole battery
REFERENCES = [("sea state", s) for s in BATTERY_SEA_STATES]  # the evaluation's DR wind there (eval.csv)
FAMILY_MEANS = [("family", w) for w in FAMILIES]  # a run's mean success over a family's conditions
PANELS = (f"DR wind and held-out winds, V_max {EVAL_V_MAX:g} m/s (training's)", "strong: the DR wind under a higher V_max")


def outcome_label(key):
    """The name of an outcome this experiment reads: the evaluation's DR wind at a battery sea
    state, a held-out condition, or a family's mean."""
    if key[0] == "sea state":
        return f"DR wind (eval.csv), sea state {key[1]}"
    if key[0] == "family":
        n = sum(c[0] == key[1] for c in BATTERY)
        return f"{key[1]}: mean of its {n} conditions"
    return condition_label(*key[1:])


def played_runs(results, method):
    """The method's finished and evaluated run folders under ``results`` whose heldout.csv holds
    every condition of the battery (``heldout_winds.conditions``)."""
    def played(run):
        path = os.path.join(run, "heldout.csv")
        return os.path.exists(path) and set(BATTERY) <= {(r["wind"], int(r["sea_state"]), float(r["v_max"]))
                                                         for r in read_csv(path)}

    return [r for r in complete_runs(results, method, 5, SEA_STATES)[0] if played(r)]


def outcomes(run):
    """``summary.run_outcomes`` of a run, with each family's mean over its conditions."""
    o = run_outcomes(run, ATTACK_SIGMA)
    return {**o, **{("family", w): float(np.mean([o[("heldout", *c)] for c in BATTERY if c[0] == w]))
                    for _, w in FAMILY_MEANS}}


def comparison_rows(per, b, a=A):
    """Method ``a`` against method ``b``: the references, a row per held-out condition
    (``claim.heldout_rows``), then each family's mean."""
    pair = [per[a], per[b]]
    rows = [compare("sea state", outcome_label(k), *[values(p, k) for p in pair]) for k in REFERENCES]
    return rows + heldout_rows(pair) + [compare("family", outcome_label(k), *[values(p, k) for p in pair])
                                        for k in FAMILY_MEANS]


def count_line(rows, labels):
    """How many held-out conditions (not the references, not the family means) each side leads."""
    held = [r for r in rows if r["comparison"] == "held-out wind"]
    ahead, behind = [sum(f(r) for r in held) for f in (lambda r: r["ci_low"] > 0, lambda r: r["ci_high"] < 0)]
    p_ahead, p_behind = [sum(r["p_permutation"] < 0.05 and f(r["difference"]) for r in held)
                         for f in (lambda d: d > 0, lambda d: d < 0)]
    return (f"Of {len(held)} held-out conditions: {labels[0]} ahead of {labels[1]} (interval above 0) in {ahead}, "
            f"behind in {behind}; p < 0.05 in {p_ahead + p_behind} ({p_ahead} ahead, {p_behind} behind).")


def main(results="results", figures="figures", a=A, against=AGAINST):
    folders = {m: played_runs(results, m) for m in METHOD_LABELS}
    if not folders[a] or not any(folders[b] for b in against):
        raise SystemExit(f"no heldout.csv of the whole battery in the finished runs of {a} and of "
                         f"{' or '.join(against)} in {results} (`python harlac.py eval RUN_DIR --wind all` writes it)")
    per = {m: [outcomes(r) for r in f] for m, f in folders.items() if f}
    print("Success in %, mean over the runs that played the whole battery; the difference's 95% interval is a "
          "percentile bootstrap over runs, in bold where it excludes 0; p: the exact two-sided permutation p-value "
          "(summary.permutation_p; 0.008 at the least for 5 runs against 5). The first rows are the evaluation's DR "
          "wind (eval.csv) at the battery's sea states, the last each family's mean over its conditions, on the "
          "same runs.\n")
    folder = data_dir("heldout", results)
    for b in (b for b in against if b in per):
        rows, labels = comparison_rows(per, b, a), (METHOD_LABELS[a], METHOD_LABELS[b])
        print(table(rows, "wind", labels=labels) + "\n\n" + count_line(rows, labels) + "\n")
        write_csv(os.path.join(folder, f"{a}-vs-{b}.csv"), KEYS, rows)
    keys = REFERENCES + [("heldout", *c) for c in BATTERY] + FAMILY_MEANS
    if a == A and all(m in per for m in CELLS.values()):
        effects = effect_rows({outcome_label(k): {c: values(per[m], k) for c, m in CELLS.items()} for k in keys})
        print("Team A's success in points: each 2 x 2 cell's mean over its runs (n), then the effects (experiments/"
              "ablation docstring) with their 95% bootstrap interval and permutation p (exact for the main effects, "
              "Monte Carlo for the interaction).\n")
        print(effects_table(effects) + "\n")
        write_csv(os.path.join(folder, "effects.csv"), EFFECT_KEYS, effects)
    elif a == A:
        print("no 2 x 2: no run of " + ", ".join(m for m in CELLS.values() if m not in per) + " played the battery\n")
    panels = {title: {} for title in PANELS}
    for k in keys[:-len(FAMILY_MEANS)]:
        panel = PANELS[k[0] == "heldout" and k[3] != EVAL_V_MAX]
        panels[panel][outcome_label(k)] = {m: values(p, k) for m, p in per.items()}
    print(f"wrote {os.path.relpath(folder)}/*.csv and {heldout_figure(panels, figures)}")


if __name__ == "__main__":
    args = results_and_figures(__spec__.name, __doc__, sides=(A, AGAINST, METHOD_LABELS))
    main(args.results, args.figures, args.a, tuple(args.b))
