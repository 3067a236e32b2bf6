"""Every figure of the paper and of its equations, rebuilt from results/ and the code.

``python harlac.py figures [--results results/] [--out figures/]``

| file                         | paper                    | from                                    |
|------------------------------|--------------------------|-----------------------------------------|
| ``fig1_flowchart.png``       | Fig. 1                   | drawn                                   |
| ``fig2_training.png``        | Fig. 2a-c                | runs' progress.csv, transitions.csv     |
| ``fig3_sea_states.png``      | Fig. 3a-c                | runs' eval.csv, scripted/eval.csv       |
| ``eq_dryden.png``            | Sec. 3.2 Step 2          | ``wind.dryden_step``                    |
| ``eq_dr_wind.png``           | Sec. 4.1                 | ``wind.StochasticWind``                 |
| ``eq_pm_spectrum.png``       | Sec. 3.2 wind-wave       | ``sea.pierson_moskowitz``, ``wave_amplitudes`` |
| ``eq_deck_motion.png``       | Sec. 3.2, Table 1        | ``sea.Sea`` in each stage               |
| ``eq_stage_ema.png``         | Sec. 3.4                 | ``curriculum.StageCurriculum``          |
| ``eq_sigma_rule.png``        | Sec. 3.5                 | ``curriculum.sigma_update``             |
| ``exposure.png``             | Sec. 5.1 (open question) | runs' exposure.csv, eval_exposure.csv   |
| ``robustness.png``           | Sec. 4.3, beyond sigma   | ``sweep.csv`` (``harlac.py sweep``)     |
| ``attack.png``               | Sec. 3.2, 3.5            | runs' attack.csv (``harlac.py attack``) |
| ``adversary_training.png``   | Sec. 3.5                 | runs' progress.csv (the wind's diagnostics) |
| ``adversary_stage3.png``     | Sec. 3.5                 | runs' attack.csv (``harlac.py attack --snapshots``) |

A run folder is ``<method>-seed<k>`` under ``--results``; every such folder must hold the
CSVs its figures read, and a missing one is an error that says how it is made. Methods
without any run folder are left out of the plots (and named in the output); so is the
scripted reference line of Fig. 3 if ``scripted/eval.csv`` is missing.
"""

import glob
import json
import os
import re
import sys

import numpy as np


sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import exposure as ex  # noqa: E402
from task import VARIANTS  # noqa: E402
from figures.common import COLORS, LABELS, MissingResults, made_by_eval, made_by_train, plt, read_needed_csv, save  # noqa: E402
from figures.ablation import ablation_cells  # noqa: E402
from figures.adversary import adversary_stage3, adversary_training  # noqa: E402
from figures.attack import attack_figure  # noqa: E402
from figures.robustness import robustness  # noqa: E402
from figures.equations import eq_deck_motion, eq_dr_wind, eq_dryden, eq_pm_spectrum, eq_sigma_rule, eq_stage_ema  # noqa: E402
from summary import METRICS, PAPER_EVAL_SUCCESS, bootstrap_ci, final_transition_steps, mean_ci  # noqa: E402
from runs import trained_steps  # noqa: E402

def still_training(run):
    """(steps trained, budget) of a run whose checkpoint is short of its config's
    ``total_steps`` (an interrupted or running reproduction job), else None."""
    ckpt, config = os.path.join(run, "checkpoint.pt"), os.path.join(run, "config.json")
    if not (os.path.exists(ckpt) and os.path.exists(config)):
        return None
    with open(config) as f:
        budget = int(json.load(f)["total_steps"])
    steps = trained_steps(run)
    return (steps, budget) if steps < budget else None


def find_runs(results):
    """{method: [run folder, ...]} of the ``<method>-seed<k>`` folders under results; runs
    still short of their training budget are left out, with a note."""
    runs = {}
    for path in sorted(glob.glob(os.path.join(results, "*-seed*"))):
        m = re.fullmatch(r"(.+)-seed(\d+)", os.path.basename(path))
        if m and m.group(1) in VARIANTS and os.path.isdir(path):
            if short := still_training(path):
                print(f"{path} is trained {short[0]:,} of {short[1]:,} steps: left out of the figures")
                continue
            runs.setdefault(m.group(1), []).append(path)
    if not runs:
        raise MissingResults(f"no run folders <method>-seed<k> under {results}; "
                             "`python harlac.py reproduce` (or train + eval) makes them.")
    return {m: runs[m] for m in VARIANTS if m in runs}  # the paper's methods first, as reproduce lists them


# ----------------------------------------------------------------- Fig. 1
def fig1_flowchart(out):
    """Fig. 1: the curriculum and adversarial training loop."""
    fig, ax = plt.subplots(figsize=(10, 5.6))
    ax.set_axis_off()
    ax.set_xlim(0, 10)
    ax.set_ylim(0, 6)
    boxes = {  # name: (x, y, width, height, text)
        "stage": (0.2, 4.3, "Stage curriculum (Sec. 3.4, Table 1)\nEMA r_bar of batch success\n"
                            "advance r_bar > 0.6, retreat < 0.3\n5-batch warm-up"),
        "env": (3.7, 2.5, "CatchEnv (Sec. 3.1)\nUR10 on a moving deck + quadrotor\nstage s: spawn, bounds, "
                          "wind, ocean\nsuccess / crash / timeout"),
        "teamA": (7.2, 4.3, "Team A (HAPPO)\ndrone + arm actors\ncritic V_A: 60-D obs + clock\nreward r_A (App. D)"),
        "teamB": (7.2, 0.5, "Team B (PPO)\nwind actor, a decision / 25 steps\ncritic V_B: 19-D obs + clock\nreward -r_A + shaping"),
        "sigma": (0.2, 0.5, "Bidirectional sigma (Sec. 3.5)\nR_adv = 1 - batch success\n"
                            "R_adv < 0.2: sigma x 1.05\nR_adv > 0.4: sigma x 0.95"),
        "wind": (3.7, 0.1, "Wind (Sec. 3.2, App. A)\nmu <- smoothed V_max tanh(a)\n+ Dryden(sigma), |v| <= V_max"),
    }
    for key, (x, y, text) in boxes.items():
        h = 1.2 if key == "wind" else 1.4
        ax.add_patch(plt.Rectangle((x, y), 2.6, h, fc="#fdf2e3" if key == "env" else "#eef3fb", ec="k", lw=1))
        ax.text(x + 1.3, y + h / 2, text, ha="center", va="center", fontsize=7.5)
    arrows = [((3.7, 3.6), (2.4, 4.3), "finished\nepisodes", (2.75, 3.75)),
              ((2.8, 5.0), (4.3, 3.9), "stage s", (3.85, 4.75)),
              ((6.3, 3.6), (7.6, 4.3), "obs, r_A", (7.35, 3.75)),
              ((7.2, 5.0), (5.7, 3.9), "thrust, body rates,\njoint targets", (6.25, 4.85)),
              ((6.3, 2.8), (7.6, 1.9), "wind obs, r_B", (7.45, 2.55)),
              ((7.2, 1.0), (6.3, 0.8), "a_wind", (6.75, 1.15)),
              ((5.0, 1.3), (5.0, 2.5), "v_wind -> drag on the drone", (5.1, 1.9)),
              ((3.7, 2.8), (2.4, 1.9), "adversary\nwin rate", (2.7, 2.55)),
              ((2.8, 1.0), (3.7, 0.8), "sigma", (3.25, 1.15))]
    for start, end, label, at in arrows:
        ax.annotate("", xy=end, xytext=start, arrowprops=dict(arrowstyle="->", lw=1.2))
        ax.text(*at, label, fontsize=7, ha="left" if at[0] == 5.1 else "center", va="center", color="0.2")
    ax.set_title("HARL-AC: curriculum and adversarial training; one iteration = rollout, HAPPO update "
                 "per team, then both curricula", fontsize=10)
    return save(fig, out, "fig1_flowchart.png")


# ----------------------------------------------------------------- Fig. 2
def training_curves(runs):
    """Per method: env-step grid (M,), rates (seeds, M, 3) on it (NaN after a run ends)."""
    curves = {}
    for method, folders in runs.items():
        tables = [read_needed_csv(os.path.join(r, "progress.csv"), made_by_train(r)) for r in folders]
        grid = sorted({int(row["env_step"]) for t in tables for row in t})
        index = {s: i for i, s in enumerate(grid)}
        rates = np.full((len(tables), len(grid), 3), np.nan)
        for k, t in enumerate(tables):
            for row in t:
                rates[k, index[int(row["env_step"])]] = [float(row[m]) for m in METRICS]
        curves[method] = (np.array(grid), rates)
    return curves


def ci_band(values):
    """Mean and 95% percentile-bootstrap CI (``bootstrap_ci``) over axis 0, ignoring NaN
    (the CI NaN where fewer than 2 values): a band of rates stays inside [0, 1]."""
    stats = np.array([bootstrap_ci(v) for v in np.moveaxis(values, 0, -1).reshape(-1, values.shape[0])])
    return stats.reshape(values.shape[1:] + (3,))


def fig2_training(runs, out):
    """Fig. 2a-c: training success / crash / timeout over env steps, mean and 95% bootstrap
    CI over seeds, with the mean (marker) and 95% Student t CI (error bar) of each kept stage
    transition, listed per method in panel (b). Every method with a curriculum is drawn
    (HARL-AC, DR and the ablation's two cells); Baseline SS4 is not (it has no stages): the
    title says so."""
    curves = training_curves({m: runs[m] for m in VARIANTS if m in runs and m != "baseline-ss4"})
    if not curves:
        raise MissingResults("Fig. 2 needs run folders of a method with a curriculum (harl-ac, dr, ...).")
    fig, axes = plt.subplots(3, 1, figsize=(10, 9.6), sharex=True)
    x_max = max(grid[-1] for grid, _ in curves.values()) / 1e6
    for i, (method, (grid, rates)) in enumerate(curves.items()):
        x = grid / 1e6
        stats = ci_band(rates)  # (M, 3 metrics, mean/lo/hi)
        trans = [final_transition_steps(read_needed_csv(os.path.join(r, "transitions.csv"), made_by_train(r)))
                 for r in runs[method]]
        kept = [sum(np.isfinite(t[k]) for t in trans) for k in range(3)]
        for j, (ax, metric) in enumerate(zip(axes, METRICS)):
            ax.plot(x, stats[:, j, 0], color=COLORS[method], lw=1.2,
                    label=f"{LABELS[method]}, {len(runs[method])} seed(s); transitions kept by "
                          f"{'/'.join(map(str, kept))} of them")
            ax.fill_between(x, stats[:, j, 1], stats[:, j, 2], color=COLORS[method], alpha=0.2, lw=0)
        listed = []
        for k in range(3):
            mean, lo, hi = mean_ci([t[k] for t in trans])
            if not np.isfinite(mean):
                continue
            listed.append(f"{k}\u2192{k + 1} {mean / 1e6:.2f} M")
            xerr = [[mean - lo], [hi - mean]] if np.isfinite(lo) else None
            for ax in axes:  # the transition: a marker at its mean, its t interval as an error bar
                ax.axvline(mean / 1e6, color=COLORS[method], lw=0.8, ls=":")
                ax.errorbar(mean / 1e6, 1.20 - 0.045 * i, xerr=None if xerr is None else np.array(xerr) / 1e6,
                            fmt="v", color=COLORS[method], ms=6, capsize=4, lw=1.4)
        # one line a method, where the crash rates are low (right of the transitions); x in axes
        # fraction, y in rate
        axes[1].text(0.99, 0.93 - 0.1 * i, f"{LABELS[method]}: " + ", ".join(listed), color=COLORS[method],
                     fontsize=8, va="center", ha="right", transform=axes[1].get_yaxis_transform(),
                     bbox=dict(fc="white", ec=COLORS[method], lw=0.6, pad=1.5))
    for ax, metric, better in zip(axes, METRICS, ("higher", "lower", "lower")):
        ax.set_ylabel(f"{metric} rate\n(last 512 episodes)")
        ax.set_ylim(-0.02, 1.24)
        ax.grid(alpha=0.3)
        ax.set_title(f"({'abc'[METRICS.index(metric)]}) training {metric} rate ({better} is better)", fontsize=9)
    axes[0].legend(fontsize=8, loc="lower right")
    axes[-1].set_xlim(0, x_max)  # a transition's CI band may run past the runs (few seeds): cut at them
    axes[-1].set_xlabel("env steps (millions)")
    missing = "" if "baseline-ss4" not in runs else (
        "\nBaseline SS4 is not drawn: it has no curriculum (stage 3 conditions at sea state 4 from the first step)")
    fig.suptitle("Training curves: mean over seeds, band 95% bootstrap CI\ntriangles on top: the stage transitions a "
                 "run kept (mean, error bar 95% t CI; dotted line at the mean), listed in (b)" + missing, fontsize=9)
    fig.tight_layout()
    return save(fig, out, "fig2_training.png")


# ----------------------------------------------------------------- Fig. 3
def fig3_sea_states(runs, results, out):
    """Fig. 3: per sea state, (a) box plots over seeds of each method's eval success (%) on an
    axis zoomed to the runs, the paper's success rates (Sec. 5.2) as diamonds beside the boxes
    (below the axis: a triangle at its edge, the value written above it) and the scripted
    controller as a reference line; (b) each run's success minus DR's mean at the same sea
    state, in points, with each method's mean; (c, d) crash and timeout rates (%) as boxes."""
    evals = {m: [read_needed_csv(os.path.join(r, "eval.csv"), made_by_eval(r)) for r in folders]
             for m, folders in runs.items()}
    scripted_path = os.path.join(results, "scripted", "eval.csv")
    scripted = {}
    if os.path.exists(scripted_path):
        scripted = {int(r["sea_state"]): r for r in read_needed_csv(scripted_path, "")}
    else:
        print(f"no {scripted_path} (`python harlac.py eval --policy scripted --out {os.path.dirname(scripted_path)}`): "
              "Fig. 3 has no scripted reference line")
    states = sorted({int(r["sea_state"]) for e in evals.values() for t in e for r in t})
    methods = [m for m in VARIANTS if m in evals]
    rates = {(m, metric): [[100 * float(r[metric]) for t in evals[m] for r in t if int(r["sea_state"]) == s]
                           for s in states] for m in methods for metric in METRICS}  # in %
    width = 0.8 / len(methods)
    pos = {m: np.arange(len(states)) + (i - (len(methods) - 1) / 2) * width for i, m in enumerate(methods)}
    fig, axes = plt.subplots(2, 2, figsize=(11, 10.2))
    boxes = dict(zip(METRICS, (axes[0, 0], axes[1, 0], axes[1, 1])))
    paper_points = []  # (x, value %, method) of Sec. 5.2's success rates
    for metric, ax in boxes.items():
        for m in methods:
            # Sec. 5.2: "Boxes use a 95% CI to determine outliers": whiskers at the 2.5 and
            # 97.5 percentiles, points beyond them drawn as outliers
            bp = ax.boxplot(rates[(m, metric)], positions=pos[m], widths=width * 0.9, patch_artist=True,
                            showfliers=True, whis=(2.5, 97.5), medianprops=dict(color="k", lw=1.5))
            for patch in bp["boxes"]:
                patch.set(facecolor=COLORS[m], alpha=0.5)
            n = len(evals[m])
            ax.plot([], [], color=COLORS[m], lw=8, alpha=0.5, label=f"{LABELS[m]}, box over its {n} runs")
            paper = PAPER_EVAL_SUCCESS.get(m, {})
            if metric == "success" and paper:  # Sec. 5.2's numbers (medians at 7/8/10), beside our boxes
                paper_points += [(x, paper[s], m) for x, s in zip(pos[m], states) if s in paper]
                ax.plot(pos[m], [paper.get(s, np.nan) for s in states], "D", color=COLORS[m], mec="k", ms=6,
                        label=f"paper, {LABELS[m]} (Sec. 5.2)")
        ax.plot([], [], color="k", lw=1.5, label="median of the runs")
        runs_values = [v for m in methods for per_state in rates[(m, metric)] for v in per_state]
        low, high = (min(runs_values), 100.0) if metric == "success" else (0.0, max(runs_values))
        margin = 0.08 * (high - low) + 0.5
        below = [p for p in paper_points if p[1] < low - margin] if metric == "success" else []
        strip = 0.14 * (high - low) if below else 0.0  # room under the runs for the paper's values below the axis
        ax.set_ylim(low - margin - strip, high + margin)  # zoomed to the runs: where the methods differ
        edge = ax.get_xaxis_transform()  # x in data, y in axes fraction
        for x, value, m in below:
            ax.plot(x, 0.0, "v", color=COLORS[m], mec="k", ms=7, transform=edge, clip_on=False)
            ax.text(x, 0.035, f"{value:.1f}", color=COLORS[m], fontsize=8, rotation=90, ha="center", va="bottom",
                    fontweight="bold", transform=edge)
        if below:
            ax.plot([], [], "v", color="0.6", mec="k", ms=7, label="paper, below the axis: at its edge, value above")
        if scripted:
            ref = [100 * float(scripted[s][metric]) if s in scripted else np.nan for s in states]
            ax.plot(np.arange(len(states)), ref, "k:", marker="x", label="scripted controller (off the axis where it "
                    "leaves it)")
        ax.set_ylabel(f"eval {metric} rate (%)")
        ax.set_title(f"({'acd'[METRICS.index(metric)]}) eval {metric} rate (%), the axis zoomed to the runs", fontsize=10)
    ax = axes[0, 1]
    dr_mean = [np.mean(v) if v else np.nan for v in rates.get(("dr", "success"), [[] for _ in states])]
    for m in methods:
        diffs = [[v - d for v in per_state] for per_state, d in zip(rates[(m, "success")], dr_mean)]
        for x, ds in zip(pos[m], diffs):
            ax.plot([x] * len(ds), ds, "o", color=COLORS[m], ms=5, alpha=0.6, mec="none")
        ax.plot(pos[m], [np.mean(d) if d else np.nan for d in diffs], "_", color=COLORS[m], ms=18, mew=2.5)
    ax.plot([], [], "o", color="0.4", ms=5, mec="none", label="(b) a run's success minus DR's mean")
    ax.plot([], [], "_", color="0.4", ms=18, mew=2.5, label="(b) their mean, per method")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_ylabel("success - DR's mean (points)")
    ax.set_title("(b) eval success minus DR's mean at the sea state, in points", fontsize=10)
    for ax in axes.ravel():
        ax.set_xticks(np.arange(len(states)), [str(s) for s in states])
        ax.set_xlabel("sea state (0/4/5 in distribution, 7/8/10 out)")
        ax.grid(alpha=0.3)
    handles = {}
    for ax in (axes[0, 0], axes[0, 1]):
        handles.update(zip(*reversed(ax.get_legend_handles_labels())))
    fig.legend(list(handles.values()), list(handles), loc="lower center", ncol=2, fontsize=10, frameon=False)
    fig.suptitle("Eval rates per sea state: boxes over each method's runs, whiskers at the 2.5 and 97.5 percentiles",
                 fontsize=11)
    fig.tight_layout(rect=(0, 0.145, 1, 1))
    return save(fig, out, "fig3_sea_states.png")


# ----------------------------------------------------------------- exposure (Sec. 5.1)
EXPOSURE_GROUPS = (("exposure.csv", "stage 2", "training, stage 2"),
                   ("exposure.csv", "stage 3", "training, stage 3"),
                   ("eval_exposure.csv", "sea state 5", "eval, sea state 5"))


def read_exposure(runs, methods):
    """{(method, file, group, quantity): (bin_low, bin_high, count summed over the seeds)}.

    A run trained before the exposure histograms existed has no exposure.csv: it is left out
    of the training rows (and named); every run needs its eval_exposure.csv.
    """
    tables = {}
    for m in methods:
        for r in runs[m]:
            for name in ("exposure.csv", "eval_exposure.csv"):
                path = os.path.join(r, name)
                if name == "exposure.csv" and not os.path.exists(path):
                    print(f"{r} has no exposure.csv (trained before the exposure histograms existed): "
                          "left out of the exposure figure's training rows")
                    continue
                read_needed_csv(path, made_by_eval(r))  # raises, saying how to make it, if missing
                for key, (lo, hi, count) in ex.read_exposure_csv(path).items():
                    k = (m, name) + key
                    tables[k] = (lo, hi, tables[k][2] + count if k in tables else count)
    return tables


def fig_exposure(runs, out):
    """Sec. 5.1: what Team A was exposed to, method by method: histograms (summed over seeds)."""
    methods = [m for m in VARIANTS if m in runs]
    tables = read_exposure(runs, methods)
    quantities = list(ex.EXPOSURE_BINS)
    fig, axes = plt.subplots(len(EXPOSURE_GROUPS), len(quantities), figsize=(18, 9))
    for i, (name, group, title) in enumerate(EXPOSURE_GROUPS):
        for j, q in enumerate(quantities):
            ax = axes[i, j]
            for m in methods:
                key = (m, name, group, q)
                if key not in tables or tables[key][2].sum() == 0:
                    continue
                lo, hi, count = tables[key]
                density = count / count.sum() / (hi - lo)
                p95 = ex.histogram_quantile(lo, hi, count, 0.95)
                ax.stairs(density, np.append(lo, hi[-1]), color=COLORS[m], lw=1.3,
                          label=f"{m}: p95 {p95:.2f}")
            ax.set_title(f"{title}: {q}", fontsize=8)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7)
            else:
                ax.text(0.5, 0.5, "no recordings", ha="center", va="center", transform=ax.transAxes)
            ax.grid(alpha=0.3)
    fig.suptitle("Sec. 5.1: exposure of Team A (density per unit; last bin holds everything beyond)", fontsize=10)
    fig.tight_layout()
    return save(fig, out, "exposure.png")


# ----------------------------------------------------------------- all
def make_all(results="results", out="figures", sweep_csv=None, attack_runs=None):
    """Rebuild every figure; returns the PNG paths. Raises MissingResults with the fix.
    ``sweep_csv`` (default ``<results>/sweep.csv``, where it exists) draws robustness.png;
    ``attack_runs`` (default: the run folders that hold an attack.csv) attack.png."""
    os.makedirs(out, exist_ok=True)
    runs = find_runs(results)
    missing = [m for m in VARIANTS if m not in runs]
    if missing:
        print(f"no run folders for {', '.join(missing)} under {results}: left out of the figures")
    default_sweep = os.path.join(results, "sweep.csv")
    sweep_csv = sweep_csv or (default_sweep if os.path.exists(default_sweep) else None)
    attack_runs = attack_runs or [r for rs in runs.values() for r in rs if os.path.exists(os.path.join(r, "attack.csv"))]
    paths = []  # these two first, so that a file given by flag that is missing fails before the rest is drawn
    if attack_runs:
        paths.append(attack_figure(attack_runs, out))
    else:
        print(f"no attack.csv in the run folders under {results} (`python harlac.py attack RUN_DIR`): no attack.png")
    if sweep_csv:
        paths.append(robustness(sweep_csv, out))
    else:
        print(f"no {default_sweep} (`python harlac.py reproduce` sweeps every run into it; or `python harlac.py "
              f"sweep RUN_DIR... --out {default_sweep}`): no robustness.png")
    for figure in (adversary_training, adversary_stage3, ablation_cells):  # drawn where the runs hold what they read
        try:
            paths.append(figure(runs, out))
        except MissingResults as e:
            print(f"{e}: no {figure.__name__}.png")
    paths += [fig1_flowchart(out), fig2_training(runs, out), fig3_sea_states(runs, results, out)]
    paths += [eq_dryden(out), eq_dr_wind(out), eq_pm_spectrum(out), eq_deck_motion(out), eq_stage_ema(out),
              eq_sigma_rule(out, runs.get("harl-ac")), fig_exposure(runs, out)]
    return paths


if __name__ == "__main__":
    for p in make_all(*sys.argv[1:3]):
        print(p)
