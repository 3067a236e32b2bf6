"""Is HARL-AC ahead of DR out of distribution, across the robustness map, and against the attacks?

Run from the repo root, after ``python harlac.py reproduce``: ``python -m experiments.claim
[--results DIR]``. The paper's claim (Sec. 5.2) is that HARL-AC keeps more success than DR
beyond the training distribution. This compares the two methods' runs (every finished
``<method>-seed<k>`` folder under DIR) three ways, each as the difference of the means over
seeds, HARL-AC - DR, with its 95% percentile-bootstrap interval over seeds
(``summary.bootstrap_difference_ci``) and the exact permutation p-value of the difference
(``summary.permutation_p``), which does not under-cover with few seeds as the interval does:

1. the paper's protocol: eval success per sea state (sigma alone rises; V_max 13 m/s),
   beside the paper's numbers;
2. the robustness map: success at every sigma x V_max of ``DIR/sweep.csv``;
3. the attack: Team A's success against each wind of the runs' ``attack.csv``, where it covers
   what ``reproduce`` asks of it (``attack.final_attack_rows``: the final checkpoint at sigma 7,
   every wind).

Prints the three as Markdown tables (the robustness map as a sigma x V_max grid of the
differences) and writes every row to ``DIR/experiments/claim/claim.csv`` (under
``results/`` by default): comparison, key, n and mean of each method, the difference, its
interval and its p-value. A difference whose interval excludes 0 is marked.
"""

import math
import os

from attack import REPORTED_WINDS, final_attack_rows
from constants import SEA_STATE_SIGMA
from experiments import data_dir, parser
from reproduce import ATTACK_SIGMA
from runs import read_csv, write_csv
from summary import PAPER_EVAL_SUCCESS, bootstrap_difference_ci, complete_runs, permutation_p

A, B = "harl-ac", "dr"
SEA_STATES = tuple(SEA_STATE_SIGMA)  # 0, 4, 5, 7, 8, 10
KEYS = ("comparison", "key", "n_harl_ac", "mean_harl_ac", "n_dr", "mean_dr", "difference", "ci_low", "ci_high",
        "p_permutation")


def runs_of(results, method):
    """The method's trained and evaluated run folders (``summary.complete_runs``, 5 seeds)."""
    return complete_runs(results, method, 5, SEA_STATES)[0]


def compare(comparison, key, a, b):
    """One row: HARL-AC's values ``a`` against DR's ``b`` (a value per run)."""
    d, lo, hi = bootstrap_difference_ci(a, b)
    mean = lambda x: sum(x) / len(x) if x else math.nan  # noqa: E731
    return {"comparison": comparison, "key": key, "n_harl_ac": len(a), "mean_harl_ac": mean(a), "n_dr": len(b),
            "mean_dr": mean(b), "difference": d, "ci_low": lo, "ci_high": hi, "p_permutation": permutation_p(a, b)}


def eval_rows(results):
    per = {m: [read_csv(os.path.join(r, "eval.csv")) for r in runs_of(results, m)] for m in (A, B)}
    return [compare("sea state", str(s), *[[float(r["success"]) for e in per[m] for r in e if int(r["sea_state"]) == s]
                                          for m in (A, B)]) for s in SEA_STATES]


def sweep_rows(results):
    path = os.path.join(results, "sweep.csv")
    if not os.path.exists(path):
        print(f"no {path} (`python harlac.py reproduce` sweeps every run into it): no robustness comparison")
        return []
    rows = read_csv(path)
    cells = sorted({(float(r["sigma"]), float(r["v_max"])) for r in rows})
    value = lambda m, c: [float(r["success"]) for r in rows  # noqa: E731
                          if r["method"] == m and (float(r["sigma"]), float(r["v_max"])) == c]
    return [compare("sigma x V_max", f"{s:g} x {v:g}", value(A, (s, v)), value(B, (s, v))) for s, v in cells]


def attack_rows(results):
    per = {m: [rs for rs in (final_attack_rows(r, ATTACK_SIGMA) for r in runs_of(results, m)) if rs is not None]
           for m in (A, B)}
    winds = [w for w in REPORTED_WINDS if w != "learned" and any(r["wind"] == w for rs in per[A] + per[B] for r in rs)]
    return [compare("attack", w, *[[float(r["success"]) for rs in per[m] for r in rs if r["wind"] == w]
                                  for m in (A, B)]) for w in winds]


def cell(r):
    pct = lambda v: f"{100 * v:+.1f}" if math.isfinite(v) else "-"  # noqa: E731
    text = pct(r["difference"]) + (f" [{pct(r['ci_low'])}, {pct(r['ci_high'])}]" if math.isfinite(r["ci_low"]) else "")
    excludes = math.isfinite(r["ci_low"]) and (r["ci_low"] > 0 or r["ci_high"] < 0)
    return f"**{text}**" if excludes else text


def table(rows, first, paper=False):
    head = f"| {first} | HARL-AC (runs) | DR (runs) | HARL-AC - DR [95% CI] | p |" + (" paper: HARL-AC / DR |" if paper else "")
    lines = [head, "|---" * (6 if paper else 5) + "|"]
    for r in rows:
        p = f"{r['p_permutation']:.3f}" if math.isfinite(r["p_permutation"]) else "-"
        line = (f"| {r['key']} | {100 * r['mean_harl_ac']:.1f} ({r['n_harl_ac']}) | {100 * r['mean_dr']:.1f} "
                f"({r['n_dr']}) | {cell(r)} | {p} |")
        if paper:
            theirs = [PAPER_EVAL_SUCCESS[m].get(int(r["key"])) for m in (A, B)]
            line += f" {theirs[0]} / {theirs[1]} |"
        lines.append(line)
    return "\n".join(lines)


def grid(rows):
    """The robustness rows as a sigma x V_max grid of HARL-AC - DR [95% CI] (rows: sigma)."""
    key = lambda r: tuple(float(x) for x in r["key"].split(" x "))  # noqa: E731
    sigmas = sorted({key(r)[0] for r in rows})
    v_maxes = sorted({key(r)[1] for r in rows})
    at = {key(r): r for r in rows}
    lines = ["| sigma \\ V_max (m/s) | " + " | ".join(f"{v:g}" for v in v_maxes) + " |", "|---" * (len(v_maxes) + 1) + "|"]
    for s in sigmas:
        lines.append(f"| {s:g} | " + " | ".join(cell(at[(s, v)]) if (s, v) in at else "" for v in v_maxes) + " |")
    n = {(r["n_harl_ac"], r["n_dr"]) for r in rows}
    return "\n".join(lines) + "\n\nHARL-AC - DR, success in points; runs (HARL-AC, DR): " + ", ".join(
        f"{a}, {b}" for a, b in sorted(n)) + "."


def main(results="results"):
    ev = eval_rows(results)
    if not any(r["n_harl_ac"] or r["n_dr"] for r in ev):
        raise SystemExit(f"no evaluated harl-ac or dr runs in {results} (`python harlac.py reproduce` makes them)")
    sw, at = sweep_rows(results), attack_rows(results)
    print("Success in %, mean over seeds; the difference's 95% interval is a percentile bootstrap over "
          "seeds, in bold where it excludes 0 (with few seeds it is too narrow: with 2 a method it spans "
          "little more than the runs themselves); p: the exact two-sided permutation p-value of the "
          "difference (summary.permutation_p; its floor is 2 / C(n_a + n_b, n_a), 0.008 for 5 runs against 5).\n")
    print(table(ev, "sea state", paper=True))
    if sw:
        print("\n" + grid(sw))
        ahead = sum(r["ci_low"] > 0 for r in sw)
        behind = sum(r["ci_high"] < 0 for r in sw)
        p_low = sum(r["p_permutation"] < 0.05 for r in sw)
        print(f"\nOf {len(sw)} cells: HARL-AC ahead (interval above 0) in {ahead}, behind in {behind}; "
              f"p < 0.05 in {p_low}.")
    if at:
        print("\n" + table(at, "wind (attack, sigma 7)"))
    path = os.path.join(data_dir("claim", results), "claim.csv")
    write_csv(path, KEYS, ev + sw + at)
    print(f"\nwrote {os.path.relpath(path)}")


if __name__ == "__main__":
    cli = parser(__spec__.name, __doc__)
    cli.add_argument("--results", default="results", help="folder of the run folders and sweep.csv (default results)")
    main(cli.parse_args().results)
