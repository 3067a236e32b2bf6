"""The 2 x 2 ablation's sigma exposure (``python -m experiments.ablation``): the sigma Team A
trained at in stage 3, per cell (wind learned or random x sigma rule bidirectional or fixed)."""

import numpy as np

from figures.common import COLORS, plt, save

CELL_STYLE = {  # method -> (label, colour): the cells named by both halves
    "harl-ac": ("HARL-AC: learned wind, bidirectional sigma", COLORS["harl-ac"]),
    "harl-ac-fixed-sigma": ("learned wind, fixed sigma", COLORS["harl-ac-fixed-sigma"]),
    "dr-bidirectional-sigma": ("DR wind, bidirectional sigma", COLORS["dr-bidirectional-sigma"]),
    "dr": ("DR: DR wind, fixed sigma", COLORS["dr"]),
}


def ablation_sigma(shares, curves, ticks, out, name="ablation_sigma.png"):
    """Left: the share of stage-3 iterations at each sigma, mean over a cell's runs (``shares``:
    {method: (len(ticks),) fractions}); right: each run's sigma over its stage-3 env steps
    (``curves``: {method: [(env steps, sigmas) per run]}). Returns the figure's path."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2), gridspec_kw={"width_ratios": (1.1, 1)})
    methods = [m for m in CELL_STYLE if m in shares]
    width = 0.8 / max(len(methods), 1)
    for k, m in enumerate(methods):
        label, colour = CELL_STYLE[m]
        left.bar(np.arange(len(ticks)) + (k - (len(methods) - 1) / 2) * width, 100 * np.asarray(shares[m]), width,
                 color=colour, label=f"{label} ({len(curves[m])} runs)")
        for steps, sigmas in curves[m]:
            right.plot(np.asarray(steps) / 1e6, sigmas, color=colour, lw=0.8, alpha=0.7)
    left.set_xticks(np.arange(len(ticks)), ticks, rotation=30, fontsize=9)
    left.set_xlabel("sigma in stage 3 (m/s)")
    left.set_ylabel("share of stage-3 iterations (%)")
    left.legend(fontsize=9, loc="upper left")
    left.set_title("Where stage 3's sigma sat")
    right.set_xlabel("env steps (M)")
    right.set_ylabel("sigma (m/s)")
    right.set_ylim(3.3, 7.3)
    right.set_title("sigma along stage 3, each run (colours as on the left)")
    fig.tight_layout()
    return save(fig, out, name)
