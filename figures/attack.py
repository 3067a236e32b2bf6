"""How far each wind lowers a frozen Team A, per method: Team A's success against the zero,
DR, scripted, worst constant corner, learned and fresh winds of ``python harlac.py attack``
(Sec. 3.2, 3.5) at each run's final checkpoint, a bar per method (mean over its runs) with a
dot per run, from each run's ``attack.csv``: ``figures/attack.png``."""

import os

import numpy as np
from matplotlib.ticker import MultipleLocator

from adversary import REPORTED_WINDS
from attack_rows import authority, run_authority
from figures.common import COLORS, LABELS, MissingResults, plt, read_needed_csv, save
from runs import read_config

WIND_ORDER = REPORTED_WINDS


def attack_figure(run_dirs, out, name="attack.png"):
    """``run_dirs``: run folders, each with the attack.csv of ``harlac.py attack RUN``."""
    per_method = {}  # method -> [{wind: success %}, ...] one dict per run
    sigmas, steps = set(), set()
    for run in run_dirs:
        rows = read_needed_csv(os.path.join(run, "attack.csv"), f"run `python harlac.py attack {run}`")
        if not rows:
            raise MissingResults(f"{run}/attack.csv has no rows: run `python harlac.py attack {run}`.")
        method = rows[0].get("method") or read_config(run).method  # an older attack.csv has no method column
        final = max(int(r["checkpoint_step"]) for r in rows)
        own = run_authority(run)  # the run's own wind model (the kit's for the reproduction's runs)
        rows = [r for r in rows if int(r["checkpoint_step"]) == final and authority(r) == own]  # not the snapshots' attacks
        per_method.setdefault(method, []).append({r["wind"]: 100 * float(r["success"]) for r in rows})
        sigmas |= {float(r["sigma"]) for r in rows}
        steps |= {int(r["checkpoint_step"]) for r in rows}
    winds = [w for w in WIND_ORDER if any(w in run for runs in per_method.values() for run in runs)]
    methods = [m for m in LABELS if m in per_method]
    width = 0.8 / len(methods)
    low = min(v for runs in per_method.values() for run in runs for v in run.values())
    floor = max(0.0, 5 * np.floor(low / 5) - 5)  # the axis starts just under the lowest run
    fig, ax = plt.subplots(figsize=(1.3 * len(winds) + 2, 3.9))
    for j, m in enumerate(methods):
        x = np.arange(len(winds)) + (j - (len(methods) - 1) / 2) * width
        values = [[run[w] for run in per_method[m] if w in run] for w in winds]
        ax.bar(x, [np.mean(v) if v else np.nan for v in values], width * 0.9, color=COLORS[m], alpha=0.6,
               label=f"{LABELS[m]} ({len(per_method[m])})")
        for xi, v in zip(x, values):
            ax.plot([xi] * len(v), v, "k.", ms=4)
            if v:
                ax.annotate(f"{np.mean(v):.1f}", (xi, floor + 0.5), ha="center", va="bottom", fontsize=7,
                            rotation=90)  # inside the bar's foot, clear of the dots
    ax.set_xticks(np.arange(len(winds)), winds, fontsize=8)
    ax.set_ylabel("Team A success (%): bar mean, dots runs")
    ax.set_ylim(floor, 101)
    cut = ""
    if floor > 0:  # the bars start at the floor, not at 0: a broken-axis mark at the foot of the y axis
        cut = f"; the axis is cut at {floor:g}%"
        for x in (0.0, 1.0):
            ax.plot([x - 0.006, x + 0.006], [-0.012, 0.012], color="k", lw=1, transform=ax.transAxes, clip_on=False)
            ax.plot([x - 0.006, x + 0.006], [0.008, 0.032], color="k", lw=1, transform=ax.transAxes, clip_on=False)
    ax.yaxis.set_major_locator(MultipleLocator(5))  # a tick at the floor, where the axis is cut
    ax.yaxis.set_minor_locator(MultipleLocator(1))
    ax.grid(axis="y", alpha=0.3)
    ax.grid(axis="y", which="minor", alpha=0.12)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=len(methods), frameon=False)
    sig = ", ".join(f"{s:g}" for s in sorted(sigmas))
    span = f"{min(steps) / 1e6:.1f}" + ("" if min(steps) == max(steps) else f"-{max(steps) / 1e6:.1f}")
    ax.set_title(f"attack: frozen Team A (mean actions), stage 3, sigma {sig}; checkpoints at {span} M steps{cut}",
                 fontsize=9)
    fig.tight_layout()
    return save(fig, out, name)
