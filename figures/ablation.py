"""The 2 x 2 ablation (``python -m experiments.ablation``): wind learned or random (DR's) x
sigma rule bidirectional or fixed. ``ablation_cells.png``: Team A's success in each cell, an
interaction plot per outcome (drawn by ``python harlac.py figures``); ``ablation_sigma.png``:
the sigma Team A trained at in stage 3, per cell (drawn by the experiment)."""

import importlib
import math

import numpy as np
from matplotlib.lines import Line2D

from constants import SEA_STATE_SIGMA
from figures.common import COLORS, MissingResults, plt, save
from summary import bootstrap_ci
from wind import WIND

CELL_STYLE = {  # method -> (label, colour): the cells named by both halves
    "harl-ac": ("HARL-AC: learned wind, bidirectional sigma", COLORS["harl-ac"]),
    "harl-ac-fixed-sigma": ("learned wind, fixed sigma", COLORS["harl-ac-fixed-sigma"]),
    "dr-bidirectional-sigma": ("DR wind, bidirectional sigma", COLORS["dr-bidirectional-sigma"]),
    "dr": ("DR: DR wind, fixed sigma", COLORS["dr"]),
}
# the right panel of ablation_sigma.png: (line style, marker at each run's stage-3 entry, offset
# in sigma); the fixed rule's runs all sit at 7, each cell drawn just above or below it
SIGMA_LINES = {"harl-ac": ("-", "o", 0.0), "harl-ac-fixed-sigma": ("--", "^", 0.06),
               "dr-bidirectional-sigma": ("-", "s", 0.0), "dr": (":", "v", -0.06)}
WINDS = {"learned": ("learned wind", COLORS["harl-ac"], "o", -0.08),  # label, colour, marker, x offset
         "random": ("DR's random wind", COLORS["dr"], "s", 0.08)}
RULES = ("fixed", "bidirectional")  # the x axis of ablation_cells.png, left to right
MIN_SPAN = 2.0  # points: the least y span of a panel, so that cells within noise look so


def ablation_sigma(shares, curves, ticks, out, name="ablation_sigma.png"):
    """Left: the share of stage-3 iterations at each sigma, mean over a cell's runs (``shares``:
    {method: (len(ticks),) fractions}); right: each run's sigma over its stage-3 env steps
    (``curves``: {method: [(env steps, sigmas) per run]}), a line style per cell, the fixed
    rule's cells drawn just above and below 7 (``SIGMA_LINES``). Returns the figure's path."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 5.0), gridspec_kw={"width_ratios": (1.1, 1)})
    methods = [m for m in CELL_STYLE if m in shares]
    width = 0.8 / max(len(methods), 1)
    for k, m in enumerate(methods):
        label, colour = CELL_STYLE[m]
        left.bar(np.arange(len(ticks)) + (k - (len(methods) - 1) / 2) * width, 100 * np.asarray(shares[m]), width,
                 color=colour, label=f"{label} ({len(curves[m])} runs)")
        style, marker, offset = SIGMA_LINES[m]
        for steps, sigmas in curves[m]:
            right.plot(np.asarray(steps) / 1e6, np.asarray(sigmas) + offset, color=colour, lw=1.1 if offset else 0.8,
                       ls=style, alpha=0.8, marker=marker, markevery=[0], ms=5)
        shift = f" (drawn at 7{offset:+g})" if offset else ""
        right.plot([], [], color=colour, ls=style, marker=marker, ms=5, label=f"{label.split(': ')[-1]}{shift}")
    left.set_xticks(np.arange(len(ticks)), ticks, rotation=30, fontsize=9)
    left.set_xlabel("sigma in stage 3 (m/s)")
    left.set_ylabel("share of stage-3 iterations (%)")
    left.legend(fontsize=9, loc="upper left")
    left.set_title("Where stage 3's sigma sat")
    right.set_xlabel("env steps (M)")
    right.set_ylabel("sigma (m/s)")
    right.set_ylim(3.3, 7.3)
    fig.legend(*right.get_legend_handles_labels(), fontsize=8, loc="lower right", ncol=2, frameon=False,
               title="right: each run's line, a marker at its stage-3 entry", title_fontsize=8)
    right.set_title("sigma along stage 3, each run\nfixed sigma sits at Table 1's 7 (its cells drawn just off it)",
                    fontsize=10)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    return save(fig, out, name)


# ----------------------------------------------------------------- the cells' success
def ablation():
    """The experiment's module (imported here: it imports this one to draw ablation_sigma.png)."""
    return importlib.import_module("experiments.ablation.__main__")


def cell_outcomes(runs):
    """{``summary.run_outcomes`` key: {(wind, rule): [success per run]}} of the eval's sea states
    and the sweep's V_max 18 m/s column, read as ``experiments.ablation`` reads them
    (``keyed_outcome_values``) from ``runs`` ({method: [run folder, ...]}). MissingResults where
    a cell has no run folder."""
    cells = ablation().CELLS
    missing = [m for m in cells.values() if not runs.get(m)]
    if missing:
        raise MissingResults(f"the 2 x 2 has no run folders of {', '.join(missing)} (`python harlac.py reproduce "
                             f"--methods {' '.join(cells.values())}` makes them)")
    values = ablation().keyed_outcome_values({c: runs[m] for c, m in cells.items()})
    return {k: v for k, v in values.items() if k[0] in ("sea state", "sweep")}


def panel_title(key):
    if key[0] == "sea state":
        return f"sea state {key[1]} (sigma {SEA_STATE_SIGMA[key[1]]:g})"
    state = [s for s, sigma in SEA_STATE_SIGMA.items() if sigma == key[1]]
    return f"sigma {key[1]:g}" + (f" (sea state {state[0]}'s)" if state else "")


def spread_labels(ys, gap):
    """y positions of text labels at ``ys``, moved apart (about their middle) to at least ``gap``."""
    order = np.argsort(ys)
    out = np.asarray(ys, float)[order].copy()
    for k in range(1, len(out)):
        if out[k] - out[k - 1] < gap:
            push = (gap - (out[k] - out[k - 1])) / 2
            out[k - 1] -= push
            out[k] += push
    placed = np.empty_like(out)
    placed[order] = out
    return placed


def cell_panel(ax, values, rng):
    """One outcome's interaction plot: x the sigma rule, a line per wind through the means of
    its two cells (in %, each with its 95% bootstrap interval and its value), its runs as
    jittered dots; the y axis zoomed to the runs (at least ``MIN_SPAN`` points)."""
    shown, means = [], {}
    for wind, (_, colour, marker, dx) in WINDS.items():
        x = np.arange(len(RULES)) + dx
        stats = [bootstrap_ci([100 * v for v in values[(wind, r)]]) for r in RULES]
        means[wind] = [s[0] for s in stats]
        for xi, r in zip(x, RULES):
            runs = [100 * v for v in values[(wind, r)]]
            ax.plot(xi + rng.uniform(-0.035, 0.035, len(runs)), runs, "o", color=colour, ms=3.5, alpha=0.45,
                    mec="none", gid=f"runs {wind} {r}")
            shown += runs
        lo, hi = np.array([[s[1], s[2]] for s in stats]).T
        ax.errorbar(x, means[wind], yerr=[np.subtract(means[wind], lo), np.subtract(hi, means[wind])], fmt="none",
                    ecolor=colour, elinewidth=1.4, capsize=3)
        ax.plot(x, means[wind], "-", color=colour, marker=marker, ms=6, mec="k", mew=0.6, lw=1.6, gid=f"means {wind}")
        shown += [v for v in (*lo, *hi) if math.isfinite(v)]
    low, high = min(shown), max(shown)
    if high - low < MIN_SPAN:  # widened about the middle, but not past 100%
        high = min(100.0, (low + high + MIN_SPAN) / 2)
        low = high - MIN_SPAN
    margin = 0.08 * (high - low)
    ax.set_ylim(low - margin, high + margin)
    gap = 0.07 * (high - low + 2 * margin)
    for k, side in enumerate((-1, 1)):  # the means' values outside the dots: fixed left, bidirectional right
        ys = spread_labels([means[w][k] for w in WINDS], gap)
        for (wind, (_, colour, _, _)), y in zip(WINDS.items(), ys):
            v = means[wind][k]
            ax.text(k + side * 0.21, y, f"{v:.1f}", color=colour, fontsize=8, va="center",
                    ha="right" if side < 0 else "left", fontweight="bold")
    ax.set_xlim(-0.88, len(RULES) - 0.12)
    ax.set_xticks(range(len(RULES)), RULES, fontsize=8)
    ax.grid(axis="y", alpha=0.3)


def ablation_cells(runs, out, name="ablation_cells.png"):
    """The 2 x 2's result: per outcome (eval at sea states 7 / 8 / 10, the sweep's V_max 18 m/s
    column at each sigma), Team A's success in each cell, mean over its runs, as an interaction
    plot. ``runs``: {method: [run folder, ...]} (``make_figures.find_runs``)."""
    values = cell_outcomes(runs)
    rows = [[k for k in values if k[0] == kind] for kind in ("sea state", "sweep")]
    rows = [r for r in rows if r]
    n = {c: len(v) for c, v in next(iter(values.values())).items()}
    fig = plt.figure(figsize=(11, 3.6 * len(rows) + 1.0), layout="constrained")
    subfigs = fig.subfigures(len(rows) + 1, 1, height_ratios=[3.6] * len(rows) + [0.75])
    rng = np.random.default_rng(0)  # the dots' jitter: the same figure every time
    heads = {"sea state": f"eval (eval.csv): the DR wind at the sea state's sigma, V_max {WIND.v_max_mps[-1]:g} m/s",
             "sweep": f"sweep (sweep.csv): the DR wind at sigma x V_max, the V_max {ablation().SWEEP_V_MAX:g} m/s "
                      "column, beyond the training cap"}
    for sub, keys in zip(subfigs, rows):
        axes = np.atleast_1d(sub.subplots(1, len(keys)))
        for ax, key in zip(axes, keys):
            cell_panel(ax, values[key], rng)
            ax.set_title(panel_title(key), fontsize=10)
            ax.set_gid(ablation().outcome_name(key))  # the experiment's name of the outcome
        axes[0].set_ylabel("Team A success (%)")
        sub.suptitle(heads[keys[0][0]], fontsize=10)
    cells = ablation().CELLS
    handles, labels = [], []
    for wind, (label, colour, marker, _) in WINDS.items():
        counts = [n[(wind, r)] for r in RULES]
        runs_n = f"{counts[0]} runs each" if len(set(counts)) == 1 else "/".join(map(str, counts)) + " runs"
        handles.append(Line2D([], [], color=colour, marker=marker, mec="k", mew=0.6))
        labels.append(f"{label}: {cells[(wind, 'fixed')]} (fixed) -> {cells[(wind, 'bidirectional')]} "
                      f"(bidirectional), {runs_n}")
    handles += [Line2D([], [], ls="none", marker="o", color="0.4", ms=3.5, alpha=0.45, mec="none"),
                (Line2D([], [], ls="none", marker="|", ms=14, mew=1.4, color="0.4"),
                 Line2D([], [], ls="none", marker="o", ms=6, color="0.4", mec="k", mew=0.6))]
    labels += ["a run (jittered)", "a cell's mean over its runs (its value beside it), bar its 95% bootstrap interval"]
    subfigs[-1].legend(handles, labels, loc="center", ncol=2, fontsize=9, frameon=False)
    fig.suptitle("The 2 x 2 ablation: Team A's success by sigma rule (x: Table 1's sigma fixed, or Sec. 3.5's "
                 "bidirectional rule)\nand wind (lines); each panel's axis zoomed to its runs", fontsize=11)
    return save(fig, out, name)
