"""Where each policy breaks: success against the wind-speed cap V_max, one panel per Dryden
sigma, a line per method (mean over its seeds, the band from the lowest to the highest
seed), from ``sweep.csv`` (``python harlac.py sweep``): ``figures/robustness.png``. A panel
whose sigma is a sea state's (DESIGN 8) is titled with that sea state."""

import os

import numpy as np

from constants import SEA_STATE_SIGMA
from figures.common import COLORS, LABELS, MissingResults, plt, read_needed_csv, save


def panel_title(sigma):
    """"sea state 7: sigma 16 m/s" for an evaluation sigma, else "sigma 12 m/s"."""
    states = [s for s, v in SEA_STATE_SIGMA.items() if v == sigma]
    return f"sea state {states[0]}: sigma {sigma:g} m/s" if states else f"sigma {sigma:g} m/s"


def robustness(sweep_csv, out):
    rows = read_needed_csv(sweep_csv, "run `python harlac.py sweep RUN_DIR... --out " + sweep_csv + "`")
    if not rows:
        raise MissingResults(f"{sweep_csv} has no rows: run `python harlac.py sweep RUN_DIR... --out {sweep_csv}`.")
    sigmas = sorted({float(r["sigma"]) for r in rows})
    methods = [m for m in LABELS if any(r["method"] == m for r in rows)]
    fig, axes = plt.subplots(1, len(sigmas), figsize=(3.2 * len(sigmas), 4.0), sharey=True, squeeze=False)
    for ax, sigma in zip(axes[0], sigmas):
        for m in methods:
            mine = [r for r in rows if r["method"] == m and float(r["sigma"]) == sigma]
            caps = sorted({float(r["v_max"]) for r in mine})
            per_cap = [[100 * float(r["success"]) for r in mine if float(r["v_max"]) == c] for c in caps]
            mean = [np.mean(v) for v in per_cap]
            seeds = len({r["run"] for r in mine})
            ax.plot(caps, mean, "o-", color=COLORS[m], lw=1.5, ms=3,
                    label=f"{LABELS[m]}, {seeds} run{'s' if seeds != 1 else ''}")
            ax.fill_between(caps, [min(v) for v in per_cap], [max(v) for v in per_cap], color=COLORS[m], alpha=0.15)
        ax.axvline(13.0, color="k", ls=":", lw=1)  # the evaluation's cap
        ax.set_title(panel_title(sigma), fontsize=10)
        ax.set_xlabel("wind-speed cap V_max (m/s)")
        ax.set_ylim(-2, 102)
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("success (%)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.935), ncol=len(methods), fontsize=9,
               frameon=False)
    fig.suptitle(f"Robustness ({os.path.basename(sweep_csv)}): success over the wind-speed cap at each sigma; DR wind, "
                 "stage 3, mean actions; line: mean over runs, band: lowest to highest run; dotted: the evaluation's "
                 "cap of 13 m/s", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.87))
    return save(fig, out, "robustness.png")
