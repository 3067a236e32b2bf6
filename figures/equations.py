"""The figures of the paper's equations, drawn from the code: ``eq_*.png`` (the table in
``figures/make_figures.py``)."""

import os

import numpy as np

import curriculum
import sea
import wind
from figures.common import made_by_train, plt, read_needed_csv, save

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
    """Sec. 3.5: sigma under the bidirectional rule, from stage 3's entry value, for a toy
    adversary whose win rate rises with sigma and falls as Team A learns (R_adv = sigma / 10 -
    0.4 batch / 200, plus noise), and in the training run(s) if given."""
    stage = curriculum.get_stage(3)
    rng = np.random.default_rng(0)
    sigmas, wins, s = [], [], stage.sigma
    for batch in range(200):
        r_adv = float(np.clip(s / 10 - 0.4 * batch / 200 + rng.normal(0, 0.05), 0, 1))
        sigmas.append(s)
        wins.append(r_adv)
        s = curriculum.sigma_update(s, r_adv, stage.sigma_min, stage.sigma_max)
    fig, axes = plt.subplots(1, 2 if runs else 1, figsize=(12 if runs else 7, 4), squeeze=False)
    a = axes[0, 0]
    a.plot(sigmas, label="sigma")
    a.plot(np.array(wins) * 10, ".", ms=3, color="0.5", label="10 R_adv (toy: sigma / 10 - Team A's skill)")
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
