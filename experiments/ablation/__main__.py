"""Which half of HARL-AC decides its place against DR out of distribution: the learned adversary or the bidirectional sigma?

Run from the repo root, after ``python harlac.py reproduce``: ``python -m experiments.ablation
[--results DIR]``. HARL-AC and DR differ in two things at once: who blows the wind (a learned
adversary, or DR's random two-process wind) and how sigma moves within stages 2-3 (the
bidirectional rule of Sec. 3.5, or Table 1's sigma held fixed). The 2 x 2 of them:

|                  | sigma bidirectional        | sigma fixed            |
|------------------|----------------------------|------------------------|
| wind learned     | ``harl-ac``                | ``harl-ac-fixed-sigma``|
| wind random (DR) | ``dr-bidirectional-sigma`` | ``dr``                 |

For each outcome (Team A's success: eval at sea states 7 / 8 / 10, the robustness map's V_max
18 m/s column at every sigma of the sweep, the attack's worst corner and fresh wind at sigma
7), with m the cell means over runs (``factorial_effects``):

- the adversary's main effect, 1/2 [(m_learned,bidir - m_random,bidir) + (m_learned,fixed - m_random,fixed)];
- the sigma rule's main effect, 1/2 [(m_learned,bidir - m_learned,fixed) + (m_random,bidir - m_random,fixed)];
- the interaction, (m_learned,bidir - m_random,bidir) - (m_learned,fixed - m_random,fixed): how much
  more the adversary gives under the bidirectional rule than under the fixed one.

Each with a 95% percentile-bootstrap interval (every cell's runs resampled apart) and a
permutation p-value: exact for the main effects (``stratified_permutation_p``: the factor's labels
permuted within each level of the other, every split enumerated), Monte Carlo for the
interaction (``interaction_permutation_p``: the residuals of the additive model permuted over
all runs; no exact permutation test of an interaction exists). Then, per cell, the sigma Team A
trained at in stage 3 (``stage3_sigma``): its mean and the share of stage-3 iterations in each
half-unit bin and at the cap of 7, drawn as ``figures/ablation_sigma.png``.

Prints both tables as Markdown and writes ``DIR/experiments/ablation/effects.csv`` and
``sigma.csv``. The cells' means and runs of the eval and sweep outcomes are drawn as
``figures/ablation_cells.png`` by ``python harlac.py figures`` (``figures.ablation``).
"""

import math
import os

import numpy as np

from experiments import data_dir, results_and_figures  # first: it sets OpenMP's wait policy before torch loads
from adversary import WORST_CORNER  # noqa: I001
from attack_rows import KIT_MODEL
from reproduce import ATTACK_SIGMA
from runs import read_csv, write_csv
from summary import BOOTSTRAP_RESAMPLES, complete_runs, resample_counts, run_outcomes, split_differences
from experiments.stage3_sigma.__main__ import CAP as SIGMA_CAP, stage_rows
from figures.ablation import ablation_sigma

# (wind, sigma rule) -> the reproduction's method name of that cell
CELLS = {("learned", "bidirectional"): "harl-ac", ("learned", "fixed"): "harl-ac-fixed-sigma",
         ("random", "bidirectional"): "dr-bidirectional-sigma", ("random", "fixed"): "dr"}
SEA_STATES = (7, 8, 10)  # the out-of-distribution sea states (Sec. 5.2)
SWEEP_V_MAX = 18.0  # the robustness map's column beyond the training V_max of 13 m/s
ATTACK_WINDS = (WORST_CORNER, "fresh")
EFFECTS = ("adversary", "sigma rule", "interaction")
INTERACTION_PERMUTATIONS = 20_000
SIGMA_BINS = tuple(np.arange(3.5, 7.0, 0.5))  # left edges of the half-unit bins below the cap
EFFECT_KEYS = ("outcome", "effect", "estimate", "ci_low", "ci_high", "p", "p_kind",
               *(f"mean_{m}" for m in CELLS.values()), *(f"n_{m}" for m in CELLS.values()))
SIGMA_KEYS = ("method", "runs", "iterations", "mean_sigma", "share_at_cap",
              *(f"share_{lo:g}_{lo + 0.5:g}" for lo in SIGMA_BINS))


# ----------------------------------------------------------------- the factorial statistics
def contrasts(m):
    """The three effects of cell means ``m`` ({(wind, rule): mean}) as the docstring defines them."""
    simple = {r: m[("learned", r)] - m[("random", r)] for r in ("bidirectional", "fixed")}  # the adversary's, per rule
    rule = (m[("learned", "bidirectional")] - m[("learned", "fixed")]
            + m[("random", "bidirectional")] - m[("random", "fixed")]) / 2
    return {"adversary": (simple["bidirectional"] + simple["fixed"]) / 2, "sigma rule": rule,
            "interaction": simple["bidirectional"] - simple["fixed"]}


def bootstrap_effects(values, level=0.95, resamples=BOOTSTRAP_RESAMPLES, seed=0):
    """{effect: (low, high)}: percentile-bootstrap intervals of the three effects, each cell's
    runs resampled with replacement apart from the others' (``summary.resample_counts``, seed
    ``seed + k`` for the k-th cell). NaN where a cell has fewer than two runs."""
    if min(len(v) for v in values.values()) < 2:
        return {e: (math.nan, math.nan) for e in EFFECTS}
    means = {c: resample_counts(len(v), resamples, seed + k) @ np.asarray(v, float) / len(v)  # (B,)
             for k, (c, v) in enumerate(sorted(values.items()))}
    boot = contrasts(means)
    return {e: tuple(float(q) for q in np.quantile(boot[e], [(1 - level) / 2, (1 + level) / 2])) for e in EFFECTS}


def stratified_permutation_p(values, factor):
    """Exact two-sided permutation p-value of the main effect of ``factor`` ("adversary" or
    "sigma rule") for cell values ``values`` ({(wind, rule): [value per run]}).

    Under the null that the factor does not matter, the runs of one level of the other factor
    are exchangeable between the factor's two levels; so the labels are permuted within each
    stratum (every split enumerated, C(10, 5) = 252 for 5 runs a cell, 252^2 pairs in all) and
    p is the share of pairs whose effect, the mean of the two strata's differences, is at least
    the observed one in size (ties counted, to 1e-12)."""
    if factor not in ("adversary", "sigma rule"):
        raise ValueError(f"factor must be 'adversary' or 'sigma rule', got {factor!r}.")
    if factor == "adversary":
        strata = [(values[("learned", r)], values[("random", r)]) for r in ("bidirectional", "fixed")]
    else:
        strata = [(values[(w, "bidirectional")], values[(w, "fixed")]) for w in ("learned", "random")]
    if any(not a or not b for a, b in strata):
        return math.nan
    d0, d1 = (split_differences(a, b) for a, b in strata)  # (C0,), (C1,)
    observed = abs(np.mean(strata[0][0]) - np.mean(strata[0][1]) + np.mean(strata[1][0]) - np.mean(strata[1][1])) / 2
    effects = (d0[:, None] + d1[None, :]) / 2  # (C0, C1): every pair of the two strata's splits
    return float(np.mean(np.abs(effects) >= observed - 1e-12))


def interaction_permutation_p(values, permutations=INTERACTION_PERMUTATIONS, seed=0):
    """Two-sided Monte Carlo permutation p-value of the interaction (ter Braak 1992).

    The additive model (cell mean = row + column effects) is fitted, its residuals permuted
    over all runs ``permutations`` times (seeded), and each time the interaction contrast is
    computed from them (it is orthogonal to the additive fit in a balanced design); p = (1 +
    the permutations at least as large as observed) / (1 + permutations). Approximate: the
    residuals are exchangeable only asymptotically."""
    if any(len(v) == 0 for v in values.values()):
        return math.nan
    cells = sorted(values)
    y = np.concatenate([np.asarray(values[c], float) for c in cells])
    label = np.concatenate([[k] * len(values[c]) for k, c in enumerate(cells)])
    means = {c: float(np.mean(values[c])) for c in cells}
    row = {w: np.mean([means[(w, r)] for r in ("bidirectional", "fixed")]) for w in ("learned", "random")}
    col = {r: np.mean([means[(w, r)] for w in ("learned", "random")]) for r in ("bidirectional", "fixed")}
    grand = np.mean(list(means.values()))
    fitted = np.array([row[cells[k][0]] + col[cells[k][1]] - grand for k in label])
    resid = y - fitted
    observed = abs(contrasts(means)["interaction"])
    rng = np.random.default_rng(seed)
    perm = resid[np.argsort(rng.random((permutations, len(y))), axis=1)]  # (P, n): permuted residuals
    onehot = (label[None, :] == np.arange(len(cells))[:, None]) / np.bincount(label)[:, None]  # (4, n)
    perm_means = perm @ onehot.T  # (P, 4): each permutation's cell means of the residuals
    stats = contrasts({c: perm_means[:, k] for k, c in enumerate(cells)})["interaction"]
    return float((1 + np.sum(np.abs(stats) >= observed - 1e-12)) / (1 + permutations))


def factorial_effects(values, permutations=INTERACTION_PERMUTATIONS):
    """The three effects' rows for cell values ``values`` ({(wind, rule): [value per run]}):
    {effect: dict(estimate, ci_low, ci_high, p, p_kind)}."""
    est = contrasts({c: float(np.mean(v)) if len(v) else math.nan for c, v in values.items()})
    ci = bootstrap_effects(values)
    p = {"adversary": stratified_permutation_p(values, "adversary"),
         "sigma rule": stratified_permutation_p(values, "sigma rule"),
         "interaction": interaction_permutation_p(values, permutations)}
    return {e: {"estimate": est[e], "ci_low": ci[e][0], "ci_high": ci[e][1], "p": p[e],
                "p_kind": "Monte Carlo" if e == "interaction" else "exact"} for e in EFFECTS}


def stage3_sigma(progress_rows, cap=SIGMA_CAP):
    """The sigma of each stage-3 iteration of one run's progress.csv rows, (k,), and the share
    of them in each bin of ``SIGMA_BINS`` and at the cap: (sigmas, shares, share at cap)."""
    s = np.array([sigma for _, sigma in stage_rows(progress_rows)])
    if len(s) == 0:
        return s, np.full(len(SIGMA_BINS), math.nan), math.nan
    at_cap = s >= cap - 1e-9
    shares = np.array([np.mean((s >= lo) & (s < lo + 0.5) & ~at_cap) for lo in SIGMA_BINS])
    return s, shares, float(np.mean(at_cap))


# ----------------------------------------------------------------- reading the runs
def outcome_name(key):
    """The ablation's name of a ``summary.run_outcomes`` key, None for an outcome it leaves out."""
    if key[0] == "sea state" and key[1] in SEA_STATES:
        return f"sea state {key[1]}"
    if key[0] == "sweep" and key[2] == SWEEP_V_MAX:
        return f"sigma {key[1]:g} x V_max {SWEEP_V_MAX:g}"
    if key[0] == "attack" and key[1] == KIT_MODEL and key[2] in ATTACK_WINDS:
        return f"attack: {key[2]}"
    return None


def keyed_outcome_values(runs):
    """{``summary.run_outcomes`` key: {cell: [Team A's success per run]}} of the outcomes the
    ablation compares (``outcome_name``), from the cells' run folders ``runs``, in the order of
    the sea states, the sweep's sigmas and the attack's winds."""
    out = {}
    for cell, folders in runs.items():
        for run in folders:
            for key, success in run_outcomes(run, ATTACK_SIGMA).items():
                if outcome_name(key):
                    out.setdefault(key, {c: [] for c in CELLS})[cell].append(success)
    kinds = ("sea state", "sweep", "attack")
    order = lambda k: (kinds.index(k[0]), ATTACK_WINDS.index(k[2]) if k[0] == "attack" else k[1])  # noqa: E731
    return {k: out[k] for k in sorted(out, key=order)}


def outcome_values(runs):
    """{outcome: {cell: [Team A's success per run]}}: ``keyed_outcome_values`` by the outcomes'
    names."""
    return {outcome_name(k): v for k, v in keyed_outcome_values(runs).items()}


def effect_rows(values):
    rows = []
    for outcome, cells in values.items():
        means = {f"mean_{m}": float(np.mean(cells[c])) if cells[c] else math.nan for c, m in CELLS.items()}
        counts = {f"n_{m}": len(cells[c]) for c, m in CELLS.items()}
        for effect, r in factorial_effects(cells).items():
            rows.append({"outcome": outcome, "effect": effect, **r, **means, **counts})
    return rows


def sigma_rows(runs):
    """The sigma table's rows (a row per cell with runs) and the figure's data: per cell the
    mean shares (bins, then the cap) and each run's (env steps, sigmas) of stage 3."""
    rows, shares, curves = [], {}, {}
    for cell, folders in runs.items():
        progress = [[r for r in read_csv(os.path.join(f, "progress.csv")) if int(r["stage"]) == 3] for f in folders]
        per = [stage3_sigma(p) for p in progress if p]  # each run's stage-3 rows only
        if not per:
            continue
        m = CELLS[cell]
        share = np.mean([p[1] for p in per], axis=0)
        shares[m] = np.append(share, np.mean([p[2] for p in per]))
        curves[m] = [([int(r["env_step"]) for r in p], [float(r["sigma"]) for r in p]) for p in progress if p]
        rows.append({"method": m, "runs": len(per), "iterations": sum(len(p[0]) for p in per),
                     "mean_sigma": float(np.mean([p[0].mean() for p in per])),
                     "share_at_cap": float(np.mean([p[2] for p in per])),
                     **{k: float(v) for k, v in zip(SIGMA_KEYS[5:], share)}})
    return rows, shares, curves


def effects_table(rows):
    pct = lambda v: f"{100 * v:+.1f}" if math.isfinite(v) else "-"  # noqa: E731
    heads = " | ".join(f"{m} (n)" for m in CELLS.values())
    lines = [f"| outcome | {heads} | adversary [95% CI], p | sigma rule [95% CI], p | interaction [95% CI], p |",
             "|---" * 8 + "|"]
    by = {}
    for r in rows:
        by.setdefault(r["outcome"], {})[r["effect"]] = r
    for outcome, effects in by.items():
        first = next(iter(effects.values()))
        cells = " | ".join(f"{100 * first[f'mean_{m}']:.1f} ({first[f'n_{m}']})" for m in CELLS.values())
        eff = " | ".join(f"{pct(r['estimate'])} [{pct(r['ci_low'])}, {pct(r['ci_high'])}], {r['p']:.3f}"
                         for r in effects.values())
        lines.append(f"| {outcome} | {cells} | {eff} |")
    return "\n".join(lines)


def sigma_table(rows):
    lines = ["| method (runs) | stage-3 iterations | mean sigma | share at the cap of 7 | "
             + " | ".join(f"[{lo:g}, {lo + 0.5:g})" for lo in SIGMA_BINS) + " |", "|---" * (4 + len(SIGMA_BINS)) + "|"]
    for r in rows:
        lines.append(f"| {r['method']} ({r['runs']}) | {r['iterations']} | {r['mean_sigma']:.2f} | "
                     f"{100 * r['share_at_cap']:.0f}% | " + " | ".join(f"{100 * r[k]:.0f}%" for k in SIGMA_KEYS[5:]) + " |")
    return "\n".join(lines)


def main(results="results", figures="figures"):
    runs = {c: complete_runs(results, m, 5, (0, 4, 5, 7, 8, 10))[0] for c, m in CELLS.items()}
    missing = [m for c, m in CELLS.items() if not runs[c]]
    if missing:
        raise SystemExit(f"no finished runs of {', '.join(missing)} in {results} (`python harlac.py reproduce "
                         f"--methods {' '.join(CELLS.values())}` makes them)")
    rows = effect_rows(outcome_values(runs))
    print("Team A's success in points: each cell's mean over its runs (n), then the effects of the 2 x 2 "
          "(experiments/ablation docstring) with their 95% bootstrap interval and permutation p (exact for "
          "the main effects, Monte Carlo for the interaction).\n")
    print(effects_table(rows))
    srows, shares, curves = sigma_rows(runs)
    print("\nThe sigma Team A trained at in stage 3 (progress.csv), mean over runs:\n")
    print(sigma_table(srows))
    folder = data_dir("ablation", results)
    write_csv(os.path.join(folder, "effects.csv"), EFFECT_KEYS, rows)
    write_csv(os.path.join(folder, "sigma.csv"), SIGMA_KEYS, srows)
    ticks = [f"{lo:g}-{lo + 0.5:g}" for lo in SIGMA_BINS] + [f"{SIGMA_CAP:g} (cap)"]
    print(f"\nwrote {os.path.relpath(folder)}/effects.csv, sigma.csv and "
          f"{ablation_sigma(shares, curves, ticks, figures)}")


if __name__ == "__main__":
    args = results_and_figures(__spec__.name, __doc__)
    main(args.results, args.figures)
