"""Sec. 5.1-5.2: the statistics of the multi-seed reproduction (``reproduce.py`` runs its jobs).

``summarize`` aggregates the run folders OUT/<method>-seed<k> into ``summary.csv``: per
method and sea state the median, mean and 95% confidence interval over seeds of the success,
crash and timeout rates (percentile bootstrap: it stays inside [0, 1]); per method the
stage-transition steps (Sec. 4.3: "a stage being progressed and never retreated to", with a
Student t interval), the final training rates and, where the runs were attacked
(``attack.py``), each wind's rates. ``merge_sweeps`` gathers the runs' ``sweep.csv`` into one.

| symbol                                            | code name                          |
|---------------------------------------------------|------------------------------------|
| 2.5 / 97.5 percentiles of B resampled means       | ``bootstrap_ci`` (rates)           |
| the same, of B differences of two groups' means   | ``bootstrap_difference_ci``        |
| share of splits with |difference| >= observed     | ``permutation_p`` (exact)          |
| mean +- t_{0.975, n-1} s / sqrt(n)                | ``mean_ci`` (transition steps)     |
| t_{0.975, nu} (Student)                           | ``t_quantile``                     |
| transition step of stage k -> k+1                 | ``final_transition_steps``         |
"""

import functools
import itertools
import math
import os
import sys

import numpy as np

from adversary import REPORTED_WINDS
from attack_rows import final_attack_rows, wind_models
from runs import eval_covers, read_csv, run_dir, trained_steps, write_csv
from sweep import SWEEP_KEYS

METRICS = ("success", "crash", "timeout")
SUMMARY_KEYS = ("method", "kind", "key", "metric", "n", "median", "mean", "ci_low", "ci_high", "ci", "paper")
BOOTSTRAP_RESAMPLES = 10_000

# Sec. 5.1-5.2, as the paper states them. Eval success in %: sea states 7/8/10 are medians
# over runs; 0/4/5 are the in-distribution success rates of the text ("97.5% vs 95.4%, ...").
# Transitions: mean env step in millions, of a 250 M budget. Training: settled success, %.
PAPER_EVAL_SUCCESS = {"harl-ac": {0: 97.5, 4: 96.3, 5: 94.0, 7: 83.2, 8: 79.3, 10: 60.0},
                      "dr": {0: 95.4, 4: 95.9, 5: 94.3, 7: 82.6, 8: 65.4, 10: 45.9},
                      "baseline-ss4": {0: 81.9}}
PAPER_TRANSITIONS_M = {"harl-ac": (37.0, 93.0, 108.0), "dr": (38.0, 94.0, 114.0)}
PAPER_TOTAL_STEPS = 250_000_000
PAPER_TRAIN_SUCCESS = {"harl-ac": 90.8, "dr": 94.3, "baseline-ss4": 91.0}


# ----------------------------------------------------------------- statistics
@functools.lru_cache(maxsize=None)
def t_quantile(p, df):
    """Student's t quantile t_{p, df} (p > 0.5): bisection on the CDF, whose integral of the
    density from 0 is taken with Simpson's rule on 4000 intervals (error well below 1e-8)."""
    log_c = math.lgamma((df + 1) / 2) - math.lgamma(df / 2) - 0.5 * math.log(df * math.pi)

    def cdf(t):
        x = np.linspace(0.0, t, 4001)
        f = np.exp(log_c - (df + 1) / 2 * np.log1p(x**2 / df))
        h = t / 4000
        return 0.5 + h / 3 * (f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum())

    lo, hi = 0.0, 1.0
    while cdf(hi) < p:
        hi *= 2
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if cdf(mid) < p else (lo, mid)
    return (lo + hi) / 2


def mean_ci(values, level=0.95):
    """Mean and the two-sided Student t confidence interval of the mean: (mean, low, high),
    mean +- t_{(1 + level) / 2, n - 1} s / sqrt(n). For quantities without bounds (the
    transition steps); a rate's interval is ``bootstrap_ci``, which cannot leave [0, 1].

    With one value the interval is undefined (NaN); with none, everything is NaN.
    """
    x = np.asarray([v for v in values if np.isfinite(v)], dtype=float)
    if len(x) == 0:
        return math.nan, math.nan, math.nan
    m = float(x.mean())
    if len(x) < 2:
        return m, math.nan, math.nan
    half = t_quantile(0.5 + level / 2, len(x) - 1) * float(x.std(ddof=1)) / math.sqrt(len(x))
    return m, m - half, m + half


@functools.lru_cache(maxsize=None)
def resample_counts(n, resamples, seed):
    """(resamples, n): how often each of n values is drawn in each bootstrap resample of n
    draws with replacement, by a seeded numpy Generator (drawn once per n, resamples, seed)."""
    idx = np.random.default_rng(seed).integers(0, n, size=(resamples, n))
    counts = np.zeros((resamples, n))
    np.add.at(counts, (np.arange(resamples)[:, None], idx), 1.0)
    counts.flags.writeable = False
    return counts


def bootstrap_ci(values, level=0.95, resamples=BOOTSTRAP_RESAMPLES, seed=0):
    """Mean and the percentile-bootstrap confidence interval of the mean over seeds:
    (mean, low, high).

    Of the n finite values x_1..x_n, draw B = ``resamples`` resamples of n values with
    replacement (seeded: the same values give the same interval), take each one's mean
    m*_b = (1/n) sum_i c_{b,i} x_i (c_{b,i}: how often x_i was drawn), and return the
    (1 - level)/2 and (1 + level)/2 quantiles of m*_1..m*_B (linear interpolation). Every
    m*_b lies in [min x, max x], so does the interval (both clipped there against rounding):
    a rate's interval stays inside [0, 1], unlike mean +- t s / sqrt(n). With few seeds it is
    narrower than the t interval (it under-covers: for n = 2 it is [min x, max x]). One value
    gives a NaN interval (one seed says nothing of the spread over seeds); none, all NaN.
    """
    x = np.asarray([v for v in values if np.isfinite(v)], dtype=float)
    if len(x) == 0:
        return math.nan, math.nan, math.nan
    m = float(np.clip(x.mean(), x.min(), x.max()))
    if len(x) < 2:
        return m, math.nan, math.nan
    means = resample_counts(len(x), resamples, seed) @ x / len(x)
    lo, hi = np.clip(np.quantile(means, [(1 - level) / 2, (1 + level) / 2]), x.min(), x.max())
    return m, float(lo), float(hi)


def bootstrap_difference_ci(a, b, level=0.95, resamples=BOOTSTRAP_RESAMPLES, seed=0):
    """mean(a) - mean(b) and its percentile-bootstrap confidence interval, for two independent
    groups of runs (two methods' seeds): (difference, low, high).

    Each resample draws len(a) values of a and, independently, len(b) of b with replacement
    (``resample_counts`` with seeds ``seed`` and ``seed + 1``); the interval is the (1 - level)/2
    and (1 + level)/2 quantiles of the B differences of their means. It lies inside
    [min a - max b, max a - min b]. NaN where either group has fewer than two finite values.
    """
    x = np.asarray([v for v in a if np.isfinite(v)], dtype=float)
    y = np.asarray([v for v in b if np.isfinite(v)], dtype=float)
    if len(x) == 0 or len(y) == 0:
        return math.nan, math.nan, math.nan
    d = float(x.mean() - y.mean())
    if len(x) < 2 or len(y) < 2:
        return d, math.nan, math.nan
    mean_x = resample_counts(len(x), resamples, seed) @ x / len(x)  # (B,) resampled means of a
    mean_y = resample_counts(len(y), resamples, seed + 1) @ y / len(y)  # (B,) of b, drawn independently
    diffs = mean_x - mean_y
    lo, hi = np.clip(np.quantile(diffs, [(1 - level) / 2, (1 + level) / 2]), x.min() - y.max(), x.max() - y.min())
    return d, float(lo), float(hi)


def permutation_p(a, b):
    """Two-sided exact permutation p-value of mean(a) - mean(b) for two groups of runs.

    Under the null hypothesis that the method does not matter, every split of the pooled
    n_a + n_b values into groups of n_a and n_b is as likely as the one observed; p is the
    share of all C(n_a + n_b, n_a) splits whose |difference of means| is at least the
    observed one (ties counted, to 1e-12). Unlike the bootstrap interval it does not
    under-cover with few runs, but it has a floor: 5 runs against 5 cannot go below
    2 / 252 = 0.008, 3 against 3 below 2 / 20 = 0.1. NaN where either group is empty.
    """
    x = [v for v in a if np.isfinite(v)]
    y = [v for v in b if np.isfinite(v)]
    if not x or not y:
        return math.nan
    observed = abs(np.mean(x) - np.mean(y))
    return float(np.mean(np.abs(split_differences(x, y)) >= observed - 1e-12))


def split_differences(a, b):
    """mean(first group) - mean(second) for every split of the pooled a ++ b into groups of
    len(a) and len(b), (C(len(a) + len(b), len(a)),); the observed split is among them."""
    pool, n = np.asarray(list(a) + list(b), dtype=float), len(a)
    splits = np.array(list(itertools.combinations(range(len(pool)), n)))  # (C, n_a): group a's members
    in_a = np.zeros((len(splits), len(pool)), dtype=bool)
    np.put_along_axis(in_a, splits, True, axis=1)
    return in_a @ pool / n - ~in_a @ pool / len(b)


def final_transition_steps(transitions):
    """Sec. 4.3: the env step at which each stage k + 1 (k = 0, 1, 2) was entered for good,
    i.e. the last k -> k + 1 transition after which the run never went below k + 1.

    ``transitions``: rows of transitions.csv (dicts with from_stage, to_stage, env_step)
    in order. Returns three env steps, NaN where the run did not keep the stage.
    """
    out = []
    for target in (1, 2, 3):
        step = math.nan
        for r in transitions:
            frm, to = int(r["from_stage"]), int(r["to_stage"])
            if frm == target - 1 and to == target:
                step = float(r["env_step"])
            elif to < target:
                step = math.nan  # retreated below the target: not kept
        out.append(step)
    return out


# ----------------------------------------------------------------- aggregation
def stats_row(method, kind, key, metric, values, paper=math.nan):
    """One summary.csv row; ``ci`` names the interval: t for transition steps, bootstrap for rates."""
    x = [v for v in values if np.isfinite(v)]
    ci = "t" if kind == "transition" else "bootstrap"
    mean, lo, hi = (mean_ci if ci == "t" else bootstrap_ci)(x)
    return {"method": method, "kind": kind, "key": key, "metric": metric, "n": len(x),
            "median": float(np.median(x)) if x else math.nan, "mean": mean, "ci_low": lo, "ci_high": hi,
            "ci": ci, "paper": paper}


def complete_runs(out, method, seeds, sea_states, total_steps=None, episodes=1):
    """The run folders of a method that are trained (to ``total_steps``, if given) and
    evaluated on their last checkpoint at the sea states; and the others, with the reason."""
    complete, left_out = [], []
    for s in range(seeds):
        run = run_dir(out, method, s)
        if not os.path.exists(os.path.join(run, "checkpoint.pt")):
            continue
        steps = trained_steps(run)
        if total_steps and steps < total_steps:
            left_out.append((run, f"trained {steps:,} of {total_steps:,} steps"))
        elif not eval_covers(run, steps, sea_states, episodes):
            left_out.append((run, "not evaluated on its last checkpoint at every sea state"))
        else:
            complete.append(run)
    return complete, left_out


def run_outcomes(run, attack_sigma):
    """Team A's success in one finished run folder, by what measured it:
    ``{("sea state", k): s, ("sweep", sigma, v_max): s, ("attack", wind model, wind): s, ("heldout",
    wind, sea state, v_max): s}`` from its eval.csv, its sweep.csv (if any), the attack rows of its
    final checkpoint at ``attack_sigma`` under each wind model (tau_mean_s, a_max_mps2) they were
    played under (``attack_rows.final_attack_rows``; none where it was not attacked) and its
    heldout.csv (if any: ``eval --wind``, ``heldout.py``). What the claim, the ablation and the
    held-out winds' experiment compare, run by run."""
    out = {("sea state", int(r["sea_state"])): float(r["success"]) for r in read_csv(os.path.join(run, "eval.csv"))}
    if os.path.exists(os.path.join(run, "sweep.csv")):
        out.update({("sweep", float(r["sigma"]), float(r["v_max"])): float(r["success"])
                    for r in read_csv(os.path.join(run, "sweep.csv"))})
    if os.path.exists(os.path.join(run, "heldout.csv")):
        out.update({("heldout", r["wind"], int(r["sea_state"]), float(r["v_max"])): float(r["success"])
                    for r in read_csv(os.path.join(run, "heldout.csv"))})
    out.update({("attack", model, r["wind"]): float(r["success"]) for model in wind_models(run)
                for r in final_attack_rows(run, attack_sigma, wind_model=model)})
    return out


def summarize(out, methods, seeds, sea_states, total_steps=None, episodes=1, attack=None):
    """summary.csv rows from the complete run folders OUT/<method>-seed<k> (``complete_runs``;
    the others are named on stderr).

    kind ``eval``: key = sea state, metric success / crash / timeout, rates in [0, 1];
    kind ``transition``: key 0->1, 1->2, 2->3, metric env_step (runs that kept the stage);
    kind ``train``: key final, the rates over the last 512 training episodes;
    kind ``attack`` (with ``attack`` = (sigma, episodes, fresh steps), over the runs whose
    attack.csv played them, ``attack_rows.final_attack_rows``, wind by wind): key = the wind, Team A's rates.
    ``paper`` is the paper's number in the same units, where it gives one.
    """
    rows = []
    for m in methods:
        runs, left_out = complete_runs(out, m, seeds, sea_states, total_steps, episodes)
        for run, why in left_out:
            print(f"left out of the summary: {run}: {why}", file=sys.stderr)
        if not runs:  # a method without one finished run has no row (not a row of n = 0)
            print(f"left out of the summary: {m}: no finished run in {out}", file=sys.stderr)
            continue
        evals = [read_csv(os.path.join(r, "eval.csv")) for r in runs]
        for s in sea_states:
            for metric in METRICS:
                values = [float(r[metric]) for e in evals for r in e if int(r["sea_state"]) == s]
                paper = PAPER_EVAL_SUCCESS.get(m, {}).get(s, math.nan) / 100 if metric == "success" else math.nan
                rows.append(stats_row(m, "eval", str(s), metric, values, paper))
        trans = [final_transition_steps(read_csv(os.path.join(r, "transitions.csv")))
                 for r in runs if os.path.exists(os.path.join(r, "transitions.csv"))]
        for k in range(3 if m != "baseline-ss4" else 0):  # Baseline SS4 has no curriculum
            paper = PAPER_TRANSITIONS_M[m][k] * 1e6 if m in PAPER_TRANSITIONS_M else math.nan
            rows.append(stats_row(m, "transition", f"{k}->{k + 1}", "env_step", [t[k] for t in trans], paper))
        finals = [read_csv(os.path.join(r, "progress.csv"))[-1] for r in runs]
        for metric in METRICS:
            paper = PAPER_TRAIN_SUCCESS.get(m, math.nan) / 100 if metric == "success" else math.nan
            rows.append(stats_row(m, "train", "final", metric, [float(f[metric]) for f in finals], paper))
        if attack is not None:
            attacked = [rs for rs in (final_attack_rows(r, *attack) for r in runs) if rs is not None]
            for wind in REPORTED_WINDS:
                for metric in METRICS:
                    values = [float(a[metric]) for rs in attacked for a in rs if a["wind"] == wind]
                    if values:
                        rows.append(stats_row(m, "attack", wind, metric, values))
    return rows


def merge_sweeps(out, methods, seeds, path):
    """One sweep.csv at ``path`` of the rows of every OUT/<method>-seed<k>/sweep.csv that
    exists (methods, then seeds, in order); returns the number of runs merged."""
    rows, merged = [], 0
    for m in methods:
        for s in range(seeds):
            run_csv = os.path.join(run_dir(out, m, s), "sweep.csv")
            if os.path.exists(run_csv):
                rows += read_csv(run_csv)
                merged += 1
    if rows:
        write_csv(path, SWEEP_KEYS, rows)
    return merged


def summary_markdown(rows):
    """The summary as the README's Markdown tables, under a line that says what they hold: eval
    success (95% bootstrap CI where n > 1), crash and timeout per sea state, the final training
    rates, and the stage transitions each method kept; the paper's beside ours."""
    by = {(r["method"], r["kind"], r["key"], r["metric"]): r for r in rows}
    methods = list(dict.fromkeys(r["method"] for r in rows))
    states = list(dict.fromkeys(r["key"] for r in rows if r["kind"] == "eval"))

    def pct(r, ci=False):
        if not r["n"]:
            return "-"
        text = f"{100 * r['mean']:.1f}"
        return text + (f" [{100 * r['ci_low']:.1f}, {100 * r['ci_high']:.1f}]" if ci and r["n"] > 1 else "")

    def paper(r):
        return f"{100 * r['paper']:.1f}" if np.isfinite(r["paper"]) else "-"

    lines = [f"Success [95% CI: percentile bootstrap over seeds, {BOOTSTRAP_RESAMPLES:,} resamples] / crash / "
             "timeout, mean over seeds, %; transitions: mean env step of the runs that kept the stage.", "",
             "| method (runs) | " + " | ".join(f"sea state {k}" for k in states) + " |",
             "|---|" + "---|" * len(states)]
    for m in methods:
        n = by[(m, "eval", states[0], "success")]["n"]
        cells = [" / ".join(pct(by[(m, "eval", k, metric)], metric == "success") for metric in METRICS)
                 for k in states]
        lines.append(f"| {m} ({n}) | " + " | ".join(cells) + " |")
        if m in PAPER_EVAL_SUCCESS:  # the paper's methods; the ablation's cells have no published row
            lines.append(f"| paper, {m} | " + " | ".join(paper(by[(m, "eval", k, "success")]) for k in states) + " |")
    lines += ["", "| method (runs) | training, last 512 episodes | paper (success) | 0->1 | 1->2 | 2->3 |",
              "|---|---|---|---|---|---|"]
    for m in methods:
        final = [by[(m, "train", "final", metric)] for metric in METRICS]
        cells = []
        for k in ("0->1", "1->2", "2->3"):
            r = by.get((m, "transition", k, "env_step"))
            if r is None:
                cells.append("no curriculum")
                continue
            ours = f"{r['mean'] / 1e6:.2f} M (kept by {r['n']})" if r["n"] else "kept by none"
            cells.append(ours + (f"; paper {r['paper'] / 1e6:.0f} M" if np.isfinite(r["paper"]) else ""))
        lines.append(f"| {m} ({final[0]['n']}) | " + " / ".join(pct(r) for r in final)
                     + f" | {paper(final[0])} | " + " | ".join(cells) + " |")
    winds = [w for w in REPORTED_WINDS if any(r["kind"] == "attack" and r["key"] == w for r in rows)]
    if winds:
        lines += ["", "Attack of the final Team A (Team A's success [95% CI], mean over the attacked runs, %):", "",
                  "| method (runs) | " + " | ".join(winds) + " |", "|---|" + "---|" * len(winds)]
        for m in methods:
            cells = [by.get((m, "attack", w, "success")) for w in winds]
            n = max((c["n"] for c in cells if c), default=0)
            if n:  # a wind fewer runs played (a run attacked before it existed) says how many did
                lines.append(f"| {m} ({n}) | " + " | ".join(
                    (pct(c, True) + ("" if c["n"] == n else f" (n={c['n']})")) if c else "-" for c in cells) + " |")
    return "\n".join(lines)


def format_summary(rows):
    """The summary as text: ours (median; mean [95% CI], n runs) beside the paper's number;
    the rates' CI is ``bootstrap_ci``, the transition steps' ``mean_ci`` (Student t)."""

    def pct(r):
        ci = "" if not np.isfinite(r["ci_low"]) else f" [{100 * r['ci_low']:.1f}, {100 * r['ci_high']:.1f}]"
        paper = f"{100 * r['paper']:.1f}" if np.isfinite(r["paper"]) else "-"
        return f"{100 * r['median']:6.1f}; {100 * r['mean']:5.1f}{ci} (n={r['n']}) | paper {paper}"

    def steps(r):
        if not r["n"]:
            return "not kept by any run" + (f" | paper {r['paper'] / 1e6:.0f} M" if np.isfinite(r["paper"]) else "")
        ci = "" if not np.isfinite(r["ci_low"]) else f" [{r['ci_low'] / 1e6:.2f}, {r['ci_high'] / 1e6:.2f}]"
        paper = f"{r['paper'] / 1e6:.0f} M of {PAPER_TOTAL_STEPS / 1e6:.0f} M" if np.isfinite(r["paper"]) else "-"
        return f"mean {r['mean'] / 1e6:.2f} M{ci} (n={r['n']}) | paper {paper}"

    lines = ["rates in %: median; mean [95% CI, percentile bootstrap] over seeds (n runs) | the paper's number "
             "(Sec. 5.1-5.2); transition steps: mean [95% CI, Student t]"]
    for r in rows:
        text = steps(r) if r["kind"] == "transition" else pct(r)
        key = f"sea state {r['key']}" if r["kind"] == "eval" else r["key"]
        lines.append(f"{r['method']:>12} {r['kind']:>10} {key:>12} {r['metric']:>8}: {text}")
    return "\n".join(lines)
