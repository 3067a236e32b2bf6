"""The held-out winds (``python -m experiments.heldout``): Team A's success per wind and method,
boxes over each method's runs as Fig. 3's, beside the DR wind of the evaluation at the same sea
states."""

import numpy as np

from figures.common import COLORS, LABELS, plt, save
from summary import bootstrap_ci


def heldout_figure(values, out, name="heldout.png"):
    """``values``: {panel title: {condition: {method: [success per run]}}}, one panel each (the
    conditions under training's V_max, and ``strong``'s). Boxes with whiskers at the 2.5 and
    97.5 percentiles (Sec. 5.2's "95% CI to determine outliers"), and each method's mean with
    its 95% percentile-bootstrap interval over runs (``summary.bootstrap_ci``). Returns the path."""
    panels = list(values.items())
    widths = [len(conditions) for _, conditions in panels]
    fig, axes = plt.subplots(1, len(panels), figsize=(15, 6.4), gridspec_kw={"width_ratios": widths}, squeeze=False)
    methods = [m for m in LABELS if any(m in per for _, c in panels for per in c.values())]
    width = 0.8 / len(methods)
    for ax, (title, conditions) in zip(axes[0], panels):
        for k, m in enumerate(methods):
            pos = np.arange(len(conditions)) + (k - (len(methods) - 1) / 2) * width
            runs = [[100 * v for v in per.get(m, [])] for per in conditions.values()]
            bp = ax.boxplot(runs, positions=pos, widths=width * 0.85, patch_artist=True, showfliers=True,
                            whis=(2.5, 97.5), medianprops=dict(color="k", lw=1.2),
                            flierprops=dict(marker="x", ms=3, mec="0.3"))
            for patch in bp["boxes"]:
                patch.set(facecolor=COLORS[m], alpha=0.5)
            ci = np.array([bootstrap_ci(r) if r else (np.nan,) * 3 for r in runs])  # (C, 3): mean, low, high
            ax.errorbar(pos, ci[:, 0], yerr=[ci[:, 0] - ci[:, 1], ci[:, 2] - ci[:, 0]], fmt="o", color=COLORS[m],
                        mec="k", ms=4, capsize=2, lw=1)
            n = max(len(r) for r in runs)
            ax.plot([], [], color=COLORS[m], lw=8, alpha=0.5, label=f"{LABELS[m]} ({n} runs)")
        ax.set_xticks(np.arange(len(conditions)), list(conditions), rotation=35, ha="right", fontsize=9)
        ax.set_ylabel("success (%)")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
    axes[0, 0].plot([], [], "o", color="0.5", mec="k", ms=4, label="mean [95% bootstrap CI over runs]")
    axes[0, 0].plot([], [], "x", ms=4, mec="0.3", label="a run beyond the whiskers")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=9, frameon=False)
    fig.suptitle("Held-out winds: success, boxes over each method's runs (whiskers at the 2.5 and 97.5 percentiles)",
                 fontsize=11)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    return save(fig, out, name)
