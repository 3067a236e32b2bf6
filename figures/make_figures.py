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

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import curriculum  # noqa: E402
import exposure as ex  # noqa: E402
import sea  # noqa: E402
import wind  # noqa: E402
from catch_env import METHODS  # noqa: E402
from reproduce import METRICS, final_transition_steps, mean_ci, read_csv, trained_steps  # noqa: E402

LABELS = {"harl-ac": "HARL-AC (adversarial)", "dr": "DR (stochastic)", "baseline-ss4": "Baseline SS4"}
COLORS = {"harl-ac": "tab:red", "dr": "tab:blue", "baseline-ss4": "tab:gray"}
DPI = 80


class MissingResults(Exception):
    """A CSV a figure needs is not there; the message says which command writes it."""


def read_needed_csv(path, how):
    """Rows of a CSV a figure needs; ``how`` says how the file is made, for the error."""
    if not os.path.exists(path):
        raise MissingResults(f"{path} is missing: {how}.")
    return read_csv(path)


def made_by_train(run):
    return f"it is written by `python harlac.py train --out {run}` (is {run} a run folder?)"


def made_by_eval(run):
    return f"run `python harlac.py eval {run}`"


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
        if m and m.group(1) in METHODS and os.path.isdir(path):
            if short := still_training(path):
                print(f"{path} is trained {short[0]:,} of {short[1]:,} steps: left out of the figures")
                continue
            runs.setdefault(m.group(1), []).append(path)
    if not runs:
        raise MissingResults(f"no run folders <method>-seed<k> under {results}; "
                             "`python harlac.py reproduce` (or train + eval) makes them.")
    return runs


def save(fig, out, name):
    path = os.path.join(out, name)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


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
        "teamA": (7.2, 4.3, "Team A (HAPPO)\ndrone + arm actors\ncritic V_A on 60-D obs\nreward r_A (App. D)"),
        "teamB": (7.2, 0.5, "Team B (PPO)\nwind actor\ncritic V_B on 19-D obs\nreward -r_A + shaping"),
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
    """Mean and 95% CI over axis 0, ignoring NaN (NaN where fewer than 2 values)."""
    stats = np.array([mean_ci(v) for v in np.moveaxis(values, 0, -1).reshape(-1, values.shape[0])])
    return stats.reshape(values.shape[1:] + (3,))


def fig2_training(runs, out):
    """Fig. 2a-c: training success / crash / timeout over env steps, mean and 95% CI over
    seeds, with the mean (line) and 95% CI (band) of each kept stage transition."""
    curves = training_curves({m: r for m, r in runs.items() if m in ("harl-ac", "dr")})
    if not curves:
        raise MissingResults("Fig. 2 needs harl-ac or dr run folders.")
    fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    x_max = max(grid[-1] for grid, _ in curves.values()) / 1e6
    for method, (grid, rates) in curves.items():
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
            for k in range(3):
                mean, lo, hi = mean_ci([t[k] for t in trans])
                if np.isfinite(mean):
                    ax.axvline(mean / 1e6, color=COLORS[method], lw=1.5)
                    if np.isfinite(lo):
                        ax.axvspan(lo / 1e6, hi / 1e6, color=COLORS[method], alpha=0.1, lw=0)
    for ax, metric, better in zip(axes, METRICS, ("higher", "lower", "lower")):
        ax.set_ylabel(f"{metric} rate\n(last 512 episodes)")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax.set_title(f"({'abc'[METRICS.index(metric)]}) training {metric} rate ({better} is better); bars: "
                     "stage transitions 0->1, 1->2, 2->3 kept by a run (mean, band 95% CI)", fontsize=9)
    axes[0].legend(fontsize=8, loc="lower right")
    axes[-1].set_xlim(0, x_max)  # a transition's CI band may run past the runs (few seeds): cut at them
    axes[-1].set_xlabel("env steps (millions)")
    fig.tight_layout()
    return save(fig, out, "fig2_training.png")


# ----------------------------------------------------------------- Fig. 3
def fig3_sea_states(runs, results, out):
    """Fig. 3a-c: per sea state, box plots over seeds of each method's eval rates, and the
    scripted controller as a reference line."""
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
    methods = [m for m in METHODS if m in evals]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    width = 0.8 / len(methods)
    for ax, metric in zip(axes, METRICS):
        for i, m in enumerate(methods):
            data = [[float(r[metric]) for t in evals[m] for r in t if int(r["sea_state"]) == s] for s in states]
            pos = np.arange(len(states)) + (i - (len(methods) - 1) / 2) * width
            # Sec. 5.2: "Boxes use a 95% CI to determine outliers": whiskers at the 2.5 and
            # 97.5 percentiles, points beyond them drawn as outliers
            bp = ax.boxplot(data, positions=pos, widths=width * 0.9, patch_artist=True, showfliers=True,
                            whis=(2.5, 97.5))
            for patch in bp["boxes"]:
                patch.set(facecolor=COLORS[m], alpha=0.5)
            ax.plot([], [], color=COLORS[m], lw=6, alpha=0.5, label=f"{LABELS[m]} ({len(evals[m])} seeds)")
        if scripted:
            ref = [float(scripted[s][metric]) if s in scripted else np.nan for s in states]
            ax.plot(np.arange(len(states)), ref, "k:", marker="x", label="scripted controller")
        ax.set_xticks(np.arange(len(states)), [str(s) for s in states])
        ax.set_xlabel("sea state (0/4/5 in distribution, 7/8/10 out)")
        ax.set_ylabel(f"{metric} rate")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax.set_title(f"({'abc'[METRICS.index(metric)]}) eval {metric} rate; whiskers 2.5-97.5 percentiles",
                     fontsize=10)
    axes[0].legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    return save(fig, out, "fig3_sea_states.png")


# ----------------------------------------------------------------- equations
def eq_dryden(out, seed=0):
    """Sec. 3.2 Step 2: Dryden sample paths, and the lag-k autocorrelation (1 - alpha)^k."""
    c = wind.WIND
    alpha, rng = c.alpha_dryden, np.random.default_rng(seed)
    steps, n = 30_000, 64
    x = np.zeros((steps, n))
    state = np.zeros(n)
    for t in range(steps):
        state = wind.dryden_step(state, rng.standard_normal(n), 1.0, alpha)
        x[t] = state
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4))
    t_s = np.arange(1500) * c.dt_s
    for sigma in (2.0, 4.0, 7.0):
        a.plot(t_s, sigma * x[-1500:, int(sigma)], lw=1, label=f"sigma = {sigma:g} m/s")
    a.set_xlabel("time (s)")
    a.set_ylabel("x_turb, one axis (m/s)")
    a.set_title(f"Dryden turbulence, alpha = V dt / L = {alpha:.4f}", fontsize=10)
    a.legend(fontsize=8)
    z = x[2000:] - x[2000:].mean(0)
    lags = np.arange(0, 1001, 20)
    acf = [float(np.mean(z[: len(z) - k] * z[k:]) / np.mean(z * z)) for k in lags]
    b.plot(lags * c.dt_s, acf, "o", ms=3, label="sample autocorrelation (64 paths)")
    b.plot(lags * c.dt_s, (1 - alpha) ** lags, "k-", lw=1, label="(1 - alpha)^k")
    b.set_xlabel("lag (s)")
    b.set_ylabel("autocorrelation")
    b.set_title(f"stationary variance sigma^2 / (1 - alpha/2): sample {np.var(z):.3f} vs "
                f"{1 / (1 - alpha / 2):.3f} (sigma = 1)", fontsize=9)
    b.legend(fontsize=8)
    for ax in (a, b):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return save(fig, out, "eq_dryden.png")


def eq_dr_wind(out, seed=0):
    """Sec. 4.1: the DR wind, slow thermals (L_slow = 2L) plus fast micro-turbulence (0.2 L)."""
    w, rng = wind.StochasticWind(1), np.random.default_rng(seed)
    steps = 3000
    slow, fast, total = np.zeros(steps), np.zeros(steps), np.zeros(steps)
    for t in range(steps):
        v = w.step(7.0, 3, rng)
        slow[t], fast[t], total[t] = w.x_slow[0, 0], w.x_fast[0, 0], v[0, 0]
    t_s = np.arange(steps) * wind.WIND.dt_s
    fig, ax = plt.subplots(figsize=(10, 3.8))
    ax.plot(t_s, slow, lw=1.2, label=f"x_slow (L = {wind.WIND.slow_scale * wind.WIND.length_scale_m:g} m)")
    ax.plot(t_s, fast, lw=0.7, label=f"x_fast (L = {wind.WIND.fast_scale * wind.WIND.length_scale_m:g} m)")
    ax.plot(t_s, total, "k", lw=0.8, alpha=0.7, label="v (sum, |v| <= V_max)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("wind, x axis (m/s)")
    ax.set_title("DR wind at sigma = 7 (stage 3): two Dryden processes of sigma / sqrt(2) each", fontsize=10)
    ax.legend(fontsize=8, ncol=3)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return save(fig, out, "eq_dr_wind.png")


def eq_pm_spectrum(out):
    """Sec. 3.2: the Pierson-Moskowitz spectrum for several sea states U, with the 8 sampled
    components A_i = sqrt(2 S(w_i) dw) that drive the deck."""
    omega = np.linspace(0.2, 3.2, 600)
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4))
    for u in (6.0, 8.0, 10.0, 13.0):
        line, = a.plot(omega, sea.pierson_moskowitz(omega, u), lw=1.2, label=f"U = {u:g} m/s")
        a.plot(sea.FREQUENCIES, sea.pierson_moskowitz(sea.FREQUENCIES, u), "o", color=line.get_color(), ms=4)
        b.stem(sea.FREQUENCIES + 0.02 * (u - 10), sea.wave_amplitudes(np.array([u]))[0], linefmt=line.get_color(),
               markerfmt="o", basefmt=" ", label=f"U = {u:g} m/s")
    a.set_xlabel("omega (rad/s)")
    a.set_ylabel("S(omega) (m^2 s)")
    a.set_title("Pierson-Moskowitz spectrum; dots: the 8 sampled frequencies", fontsize=10)
    b.set_xlabel("omega_i (rad/s)")
    b.set_ylabel("A_i (m)")
    b.set_title("component amplitudes A_i = sqrt(2 S(omega_i) d omega)", fontsize=10)
    for ax in (a, b):
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return save(fig, out, "eq_pm_spectrum.png")


def eq_deck_motion(out, seed=0, wind_speed=10.0):
    """Sec. 3.2 and Table 1: the deck's 5-DOF motion in each stage for a steady 10 m/s wind;
    stages 0-2 are gated to exactly zero (the sea state U is filtered all the same)."""
    steps = 1500
    fig, axes = plt.subplots(5, 1, figsize=(10, 9), sharex=True)
    t_s = np.arange(steps) * sea.CONTROL_DT_S
    for stage in range(4):
        s = sea.Sea(1)
        s.reset([0], np.random.default_rng(seed))
        motion = np.array([s.step(np.array([wind_speed]), t, stage)[0] for t in t_s])  # (T, 5)
        for d, ax in enumerate(axes):
            ax.plot(t_s, motion[:, d], lw=1.5 if stage == 3 else 1, label=f"stage {stage}")
    units = ("m", "m", "m", "rad", "rad")
    for ax, name, unit in zip(axes, sea.DOF_NAMES, units):
        ax.set_ylabel(f"{name} ({unit})")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, ncol=4)
    axes[0].set_title(f"deck motion for a steady {wind_speed:g} m/s wind: ocean only in stage 3 (Table 1)",
                      fontsize=10)
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    return save(fig, out, "eq_deck_motion.png")


def eq_stage_ema(out):
    """Sec. 3.4: the asymmetric EMA (beta 0.02 up, 0.10 down) of the batch success rate with
    warm-up; a competent policy advances, a collapse retreats."""
    sched = [0.9] * 60 + [0.1] * 25 + [0.85] * 60  # success rate of each 512-episode batch
    cur = curriculum.StageCurriculum()
    for b, r in enumerate(sched):
        successes = np.zeros(curriculum.BATCH_EPISODES, dtype=bool)
        successes[: round(r * curriculum.BATCH_EPISODES)] = True
        cur.record(successes, b)
    h = cur.history
    fig, ax = plt.subplots(figsize=(10, 4))
    x = [e["batch"] for e in h]
    ax.plot(x, [e["success_rate"] for e in h], ".", color="0.5", ms=4, label="batch success rate r")
    ax.plot(x, [e["r_bar"] for e in h], color="tab:purple", lw=1.5, label="r_bar (EMA)")
    ax.axhline(curriculum.ADVANCE_THRESHOLD, color="tab:green", ls="--", lw=1, label="advance 0.6")
    ax.axhline(curriculum.RETREAT_THRESHOLD, color="tab:red", ls="--", lw=1, label="retreat 0.3")
    ax2 = ax.twinx()
    ax2.step(x, [e["stage"] for e in h], where="post", color="k", lw=1, label="stage")
    ax2.set_ylabel("stage")
    ax2.set_yticks(range(4))
    warm = [e["batch"] for e in h if e["warmup"]]
    ax.plot(warm, [0.02] * len(warm), "|", color="tab:orange", label="warm-up batch (no update)")
    ax.set_xlabel("batch of 512 episodes")
    ax.set_ylabel("rate")
    ax.set_ylim(0, 1)
    ax.set_title("stage curriculum on a scripted success sequence: advance, collapse, retreat, "
                 "recovery", fontsize=10)
    ax.legend(fontsize=7, loc="center right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return save(fig, out, "eq_stage_ema.png")


def eq_sigma_rule(out, runs=None):
    """Sec. 3.5: sigma under the bidirectional rule, for a toy adversary whose win rate
    rises with sigma (R_adv = sigma / 10 plus noise), and in the training run(s) if given."""
    stage = curriculum.get_stage(3)
    rng = np.random.default_rng(0)
    sigmas, wins, s = [], [], stage.sigma_min
    for _ in range(200):
        r_adv = float(np.clip(s / 10 + rng.normal(0, 0.05), 0, 1))
        sigmas.append(s)
        wins.append(r_adv)
        s = curriculum.sigma_update(s, r_adv, stage.sigma_min, stage.sigma_max)
    fig, axes = plt.subplots(1, 2 if runs else 1, figsize=(12 if runs else 7, 4), squeeze=False)
    a = axes[0, 0]
    a.plot(sigmas, label="sigma")
    a.plot(np.array(wins) * 10, ".", ms=3, color="0.5", label="10 R_adv (toy: R_adv ~ sigma / 10)")
    band = curriculum.ADV_TARGET + np.array([-1, 1]) * curriculum.ADV_BAND
    a.axhspan(*(10 * band), color="tab:green", alpha=0.1, label="10 x [0.2, 0.4]: sigma holds")
    a.axhline(stage.sigma_max, color="k", ls=":", lw=1, label="stage-3 bounds")
    a.axhline(stage.sigma_min, color="k", ls=":", lw=1)
    a.set_xlabel("batch")
    a.set_ylabel("sigma (m/s)")
    a.set_title("bidirectional sigma rule, toy adversary", fontsize=10)
    a.legend(fontsize=7)
    a.grid(alpha=0.3)
    if runs:
        b = axes[0, 1]
        for r in runs:
            rows = read_needed_csv(os.path.join(r, "progress.csv"), made_by_train(r))
            x = [int(row["env_step"]) / 1e6 for row in rows]
            b.plot(x, [float(row["sigma"]) for row in rows], lw=1, label=f"sigma, {os.path.basename(r)}")
            b.plot(x, [float(row["stage"]) for row in rows], lw=0.8, ls="--", color="k")
        b.set_xlabel("env steps (millions)")
        b.set_ylabel("sigma (m/s); dashed: stage")
        b.set_title("sigma in the HARL-AC training run(s)", fontsize=10)
        b.legend(fontsize=7)
        b.grid(alpha=0.3)
    fig.tight_layout()
    return save(fig, out, "eq_sigma_rule.png")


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
    """Sec. 5.1: what Team A was exposed to, HARL-AC vs DR: histograms (summed over seeds)."""
    methods = [m for m in ("harl-ac", "dr") if m in runs]
    if not methods:
        raise MissingResults("the exposure figure needs harl-ac or dr run folders.")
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
def make_all(results="results", out="figures"):
    """Rebuild every figure; returns the PNG paths. Raises MissingResults with the fix."""
    os.makedirs(out, exist_ok=True)
    runs = find_runs(results)
    missing = [m for m in METHODS if m not in runs]
    if missing:
        print(f"no run folders for {', '.join(missing)} under {results}: left out of the figures")
    paths = [fig1_flowchart(out), fig2_training(runs, out), fig3_sea_states(runs, results, out)]
    paths += [eq_dryden(out), eq_dr_wind(out), eq_pm_spectrum(out), eq_deck_motion(out), eq_stage_ema(out),
              eq_sigma_rule(out, runs.get("harl-ac")), fig_exposure(runs, out)]
    return paths


if __name__ == "__main__":
    for p in make_all(*sys.argv[1:3]):
        print(p)
