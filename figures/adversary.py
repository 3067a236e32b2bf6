"""The wind adversary through training and along stage 3 (Sec. 3.5: does it keep attacking?).

``adversary_training.png``: the wind agent's diagnostics in progress.csv (``adversary.py``)
against env steps, a thin line per run and the mean over runs per method (where all have values): the share of its
mean actions at the box's edge, their spread over the states, the share of draws the env clips
and the speed of the target wind it asks for.
``adversary_stage3.png``: Team A's success along stage 3, one attack per snapshot
(``harlac.py attack RUN --snapshots``): against its own wind at its mean, the zero action, the
worst corner and the best of the scripted winds, mean over a method's runs with a thin line
per run.
"""

import os

import numpy as np

from adversary import DIAGNOSTIC_KEYS
from attack_rows import authority, run_authority
from figures.common import COLORS, LABELS, MissingResults, plt, read_needed_csv, save

PANELS = {"wind_saturated": "mean at the edge (share of axes, |a| > 0.95)",
          "wind_spread": "spread of the mean over states (per-axis std)",
          "wind_clipped": "draws clipped by the env (share of axes)",
          "wind_target_mps": "target wind speed (m/s)"}
SCRIPTED = ("dr", "push-away", "push-along-velocity")
STAGE3_LINES = {"learned": ("its own wind", "-"), "zero": ("zero action", ":"), "worst-corner": ("worst corner", "--"),
                "best-scripted": ("best scripted", "-.")}


def common_grid(steps):
    """The env steps of every series that lie where all of them have values: the mean over
    runs is drawn only there, not over fewer runs where some have ended."""
    low, high = max(s[0] for s in steps), min(s[-1] for s in steps)
    grid = np.unique(np.concatenate(steps))
    return grid[(grid >= low) & (grid <= high)]


def diagnostic_series(run):
    """(env steps, {key: values}) of a run's iterations that logged the wind's diagnostics."""
    rows = [r for r in read_needed_csv(os.path.join(run, "progress.csv"), f"train {run}") if r.get("wind_saturated")]
    steps = np.array([int(r["env_step"]) for r in rows])
    return steps, {k: np.array([float(r[k]) for r in rows]) for k in DIAGNOSTIC_KEYS}


def adversary_training(runs, out, name="adversary_training.png", labels=LABELS, colors=COLORS):
    """``runs``: {method: [run folder, ...]}; only runs with diagnostics in progress.csv are drawn.
    ``labels``, ``colors``: per key of ``runs`` (default the methods')."""
    drawn = {m: [r for r in rs if len(diagnostic_series(r)[0])] for m, rs in runs.items()}
    drawn = {m: rs for m, rs in drawn.items() if rs}
    if not drawn:
        raise MissingResults("no run's progress.csv holds the wind's diagnostics (wind_saturated ...): "
                             "train a harl-ac run with this version")
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    for ax, (key, title) in zip(axes.ravel(), PANELS.items()):
        for m, rs in drawn.items():
            series = [diagnostic_series(r) for r in rs]
            for steps, values in series:
                ax.plot(steps / 1e6, values[key], color=colors[m], lw=0.5, alpha=0.4)
            grid = common_grid([s for s, _ in series])
            mean = np.mean([np.interp(grid, s, v[key]) for s, v in series], axis=0)
            ax.plot(grid / 1e6, mean, color=colors[m], lw=1.5, label=f"{labels[m]} ({len(rs)})")
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("env steps (M)")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("the wind agent through training, over its decisions in each iteration (stages 2-3)", fontsize=10)
    fig.tight_layout()
    return save(fig, out, name)


def snapshot_success(run, sigma=7.0):
    """{line: (snapshot steps, Team A success %)} of a run's attack.csv at ``sigma`` under its
    own wind model (``attack_rows.run_authority``), over the checkpoints that have a worst corner
    (the snapshots' attacks); ``best-scripted`` is the lowest success of the scripted winds at each."""
    rows = [r for r in read_needed_csv(os.path.join(run, "attack.csv"), f"run `python harlac.py attack {run} "
            "--snapshots`") if float(r["sigma"]) == sigma and authority(r) == run_authority(run)]
    by_step = {}
    for r in rows:
        by_step.setdefault(int(r["checkpoint_step"]), {})[r["wind"]] = 100 * float(r["success"])
    steps = sorted(s for s, winds in by_step.items() if "worst-corner" in winds)
    out = {}
    for line in STAGE3_LINES:
        pick = ((lambda w: min(w[k] for k in SCRIPTED if k in w) if any(k in w for k in SCRIPTED) else None)
                if line == "best-scripted" else (lambda w, line=line: w.get(line)))
        points = [(s, pick(by_step[s])) for s in steps]
        points = [(s, v) for s, v in points if v is not None]
        if points:
            out[line] = (np.array([p[0] for p in points]), np.array([p[1] for p in points]))
    return out


def adversary_stage3(runs, out, sigma=7.0, name="adversary_stage3.png", labels=LABELS, colors=COLORS):
    """``runs``: {method: [run folder, ...]} whose attack.csv holds snapshot attacks at ``sigma``;
    ``labels``, ``colors``: per key of ``runs`` (default the methods')."""
    drawn = {m: [s for s in (snapshot_success(r, sigma) for r in rs) if len(s.get("worst-corner", ((),))[0]) > 1]
             for m, rs in runs.items()}
    drawn = {m: series for m, series in drawn.items() if series}
    if not drawn:
        raise MissingResults(f"no attack.csv holds snapshot attacks at sigma {sigma:g}: run `python harlac.py "
                             f"attack RUN --snapshots --sigma {sigma:g}`")
    fig, axes = plt.subplots(1, len(drawn), figsize=(max(10, 4 * len(drawn)), 5.6), sharey=True, squeeze=False)
    for ax, (m, series) in zip(axes[0], drawn.items()):
        for line, (label, style) in STAGE3_LINES.items():
            have = [s[line] for s in series if line in s]
            if not have:
                continue
            for steps, values in have:
                ax.plot(steps / 1e6, values, color="k", ls=style, lw=0.6, alpha=0.35)
            grid = common_grid([s for s, _ in have])
            mean = np.mean([np.interp(grid, s, v) for s, v in have], axis=0)
            ax.plot(grid / 1e6, mean, color=colors[m], ls=style, lw=1.6, label=label)
        ax.plot([], [], color="k", lw=0.6, alpha=0.35, label="thin grey: each run, in the same line style")
        ax.set_title(f"{labels[m]}:\nthe mean of its {len(series)} runs (coloured)", fontsize=10)
        ax.set_xlabel("env steps of the snapshot (M)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    axes[0, 0].set_ylabel(f"Team A success (%) at sigma {sigma:g}")
    fig.suptitle("Attacks along stage 3: Team A's snapshots, mean actions, 512 episodes a wind", fontsize=11)
    fig.tight_layout()
    return save(fig, out, name)
