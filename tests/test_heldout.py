"""Tests of the held-out winds (heldout_winds.py) and their battery (heldout.py, `eval --wind`).

Property tests of each family's defining equation (the 1-cosine gust, the prevailing wind's
draw, the halves' stationary variances), differential tests of the winds against the DR wind
they build on, the battery on real PyBullet with a tiny budget, and a check that the paper's
evaluation and the training winds are what they were without the battery.
"""

import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

import harlac
import heldout
import heldout_winds as hw
import runs
import sweep
from test_results_kept import tiny_run  # noqa: F401 (the fixture: a run trained 64 steps)
from wind import WIND, StochasticWind, dr_stationary_variance, dryden_step, dryden_stationary_variance

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
UNCLAMPED = dataclasses.replace(WIND, v_max_mps=(0.0, 0.0, 1e9, 1e9))  # so that the clamp never acts
amplitudes, lengths = st.floats(0.0, 50.0), st.floats(0.1, 100.0)


# ----------------------------------------------------------------- gusts
@given(amplitudes, lengths, st.floats(0.0, 1.0))
@example(13.0, 5.0, 0.5)  # the peak
def test_one_minus_cosine_is_a_symmetric_pulse_from_0_to_v_m_and_back(amplitude, length, u):
    """(V_m / 2)(1 - cos(pi x / d_m)) on [0, 2 d_m]: 0 at both ends, V_m at x = d_m, symmetric
    about it, within [0, V_m], rising on the first half (MIL-F-8785C's ramp), 0 outside."""
    x = 2.0 * length * u
    v = hw.one_minus_cosine(x, amplitude, length)
    tol = 1e-12 * max(amplitude, 1.0)
    assert -tol <= v <= amplitude + tol
    assert hw.one_minus_cosine(2.0 * length - x, amplitude, length) == pytest.approx(v, abs=1e-9 * max(amplitude, 1.0))
    assert hw.one_minus_cosine(0.0, amplitude, length) == 0.0
    assert hw.one_minus_cosine(2.0 * length, amplitude, length) == pytest.approx(0.0, abs=tol)
    assert hw.one_minus_cosine(length, amplitude, length) == amplitude  # cos(pi) = -1 exactly
    assert hw.one_minus_cosine(-1e-9 - x, amplitude, length) == 0.0
    assert hw.one_minus_cosine(2.0 * length * (1.0 + 1e-9) + x, amplitude, length) == 0.0
    if u < 0.5:  # the rising half grows towards the peak
        assert hw.one_minus_cosine(min(x + 0.01 * length, length), amplitude, length) >= v - tol


@given(st.integers(0, 2**32 - 1), st.integers(1, 16), st.floats(1.0, 40.0))
def test_gust_draws_lie_in_their_ranges_and_blow_along_a_unit_direction(seed, n, v_max):
    """A gust's amplitude, length and start lie in GustFamily's ranges; its direction is a unit
    vector, and its wind at time t is the 1-cosine of x = V (t - t_0) along it."""
    family = hw.FAMILIES["gusts"]
    g = hw.draw_gusts(np.random.default_rng(seed), n, v_max)
    lo, hi = family.amplitude_fraction
    assert np.all((g["amplitude"] >= lo * v_max) & (g["amplitude"] <= hi * v_max))
    assert np.all((g["length"] >= family.length_m[0]) & (g["length"] <= family.length_m[1]))
    assert np.all((g["start"] >= family.start_s[0]) & (g["start"] <= family.start_s[1]))
    np.testing.assert_allclose(np.linalg.norm(g["direction"], axis=1), 1.0, rtol=1e-12)
    t = g["start"] + g["length"] / family.airspeed_mps  # each gust's peak
    np.testing.assert_allclose(hw.gust_velocity(t, g, family.airspeed_mps), g["amplitude"][:, None] * g["direction"],
                               rtol=1e-9, atol=1e-9)


def test_gust_wind_is_the_dr_wind_plus_its_gust():
    """Without a gust (amplitude 0) GustWind is the evaluation's DR wind bit for bit, resets
    included; with one and no clamp, the difference from the DR wind is the episode's gust at t
    = steps since its start x dt."""
    silent = dataclasses.replace(hw.FAMILIES["gusts"], amplitude_fraction=(0.0, 0.0))
    for family, constants in ((silent, WIND), (hw.FAMILIES["gusts"], UNCLAMPED)):
        gust, dr = hw.GustWind(5, np.random.default_rng(9), constants, family), StochasticWind(5, constants)
        rng, rng_dr = np.random.default_rng(3), np.random.default_rng(3)  # the same turbulence noise
        since = np.zeros(5, dtype=int)
        for t in range(400):
            if t in (120, 260):
                for w in (gust, dr):
                    w.reset(np.array([1, 3]))
                since[[1, 3]] = 0
            v, v_dr = gust.step(16.0, 3, rng), dr.step(16.0, 3, rng_dr)
            if family is silent:
                np.testing.assert_array_equal(v, v_dr)
            else:
                want = hw.gust_velocity(since * WIND.dt_s, gust.gusts, family.airspeed_mps)
                np.testing.assert_allclose(v - v_dr, want, rtol=0, atol=1e-9)
            since += 1
    assert np.any(gust.gusts["amplitude"] > 0)


# ----------------------------------------------------------------- the prevailing wind
@given(st.integers(0, 2**32 - 1), st.integers(1, 16), st.floats(1.0, 40.0))
def test_prevailing_wind_is_horizontal_up_to_v_max_and_blows_from_the_first_step(seed, n, v_max):
    """The drawn mean wind's speed lies in [0, V_max] and its direction is a horizontal unit
    vector; without turbulence the wind at the episode's first step (t = 0) is that mean, and
    stays it."""
    mean = hw.draw_prevailing(np.random.default_rng(seed), n, v_max)
    speed = np.linalg.norm(mean, axis=1)
    assert np.all((speed >= 0.0) & (speed <= v_max * (1 + 1e-12))) and np.all(mean[:, 2] == 0.0)
    direction = hw.unit_vectors(np.random.default_rng(seed), n, horizontal=True)
    np.testing.assert_allclose(np.linalg.norm(direction, axis=1), 1.0, rtol=1e-12)
    caps = dataclasses.replace(WIND, v_max_mps=(0.0, 0.0, 10.0, v_max))
    wind = hw.PrevailingWind(n, np.random.default_rng(seed), caps)
    wind.reset(slice(None))
    first = wind.step(0.0, 3, np.random.default_rng(0))
    np.testing.assert_array_equal(first, wind.mean)
    assert np.all(np.linalg.norm(wind.mean, axis=1) <= v_max * (1 + 1e-12))
    np.testing.assert_array_equal(wind.step(0.0, 3, np.random.default_rng(0)), first)
    np.testing.assert_array_equal(wind.mean_wind, wind.mean)


# ----------------------------------------------------------------- the spectrum's halves
@given(st.floats(0.0, 50.0), st.floats(1e-4, 0.5), st.floats(1e-4, 0.5))
def test_each_half_carries_the_variance_the_dr_wind_splits(sigma, a_slow, a_fast):
    """At the full sigma each half's stationary variance is sigma^2 / (1 - alpha / 2), the
    Dryden recursion's; the DR wind, two processes of sigma / sqrt(2), has their mean."""
    slow, fast = hw.FAMILIES["slow"], hw.FAMILIES["fast"]
    assert slow.sigma_fraction == fast.sigma_fraction == 1.0
    v_slow, v_fast = hw.half_stationary_variance(sigma, a_slow, slow), hw.half_stationary_variance(sigma, a_fast, fast)
    assert v_slow == pytest.approx(sigma**2 / (1.0 - a_slow / 2.0), rel=1e-12, abs=1e-300)
    assert dr_stationary_variance(sigma, a_slow, a_fast) == pytest.approx((v_slow + v_fast) / 2, rel=1e-12, abs=1e-300)


@pytest.mark.parametrize("process", ["slow", "fast"])
def test_half_wind_is_one_dryden_process_at_sigma(process):
    """HalfWind steps x <- (1 - alpha) x + sigma sqrt(2 alpha) n with its process's alpha (the
    noise drawn as one (N, 3) array a step), clamped at V_max."""
    family = hw.FAMILIES[process]
    wind, rng, oracle_rng = hw.HalfWind(4, None, WIND, family), np.random.default_rng(2), np.random.default_rng(2)
    x, clamped = np.zeros((4, 3)), 0
    for _ in range(300):
        x = dryden_step(x, oracle_rng.standard_normal((4, 3)), 16.0, family.alpha(WIND))
        v = wind.step(16.0, 3, rng)
        norm = np.linalg.norm(x, axis=1, keepdims=True)
        np.testing.assert_allclose(v, x * np.minimum(1.0, WIND.v_max(3) / norm), rtol=1e-12)
        clamped += int((norm > WIND.v_max(3)).sum())
    assert clamped > 0


@pytest.mark.parametrize("process", ["slow", "fast"])
def test_half_stationary_variance_is_measured(process):
    """A seeded 256 env x 10k step run of each half at sigma 7 (L = 2 m, so that alpha_slow =
    0.025 and alpha_fast = 0.25 resolve the (1 - alpha / 2) factor; no clamp) has the per-axis
    variance sigma^2 / (1 - alpha / 2) within 5 standard errors (n_eff of an AR(1) series, as
    tests/test_wind.py's DR test)."""
    constants, family, sigma = dataclasses.replace(UNCLAMPED, length_scale_m=2.0), hw.FAMILIES[process], 7.0
    alpha = family.alpha(constants)
    wind, rng = hw.HalfWind(256, None, constants, family), np.random.default_rng(5)
    for _ in range(int(10 / alpha)):  # burn-in from the zero state
        wind.step(sigma, 3, rng)
    sum_sq = np.zeros(3)
    for _ in range(10_000):
        sum_sq += np.sum(wind.step(sigma, 3, rng) ** 2, axis=0)
    var = hw.half_stationary_variance(sigma, alpha, family)
    assert var == pytest.approx(dryden_stationary_variance(sigma, alpha))
    rho, n = 1.0 - alpha, 10_000 * 256
    tol = 5.0 * var * np.sqrt(2.0 * (1.0 + rho**2) / (n * (1.0 - rho**2)))
    if process == "fast":
        assert abs(var - sigma**2) > tol  # the run tells the recursion's factor from plain sigma^2
    np.testing.assert_allclose(sum_sq / n, var, rtol=0, atol=tol)


@pytest.mark.parametrize("name", ["gusts", "prevailing", "slow", "fast"])
def test_calm_stages_give_no_wind(name):
    """Appendix A: stages 0-1 have no wind, held-out or not."""
    wind = hw.wind_model(name, np.random.default_rng(0))(3)
    wind.reset(slice(None))
    rng = np.random.default_rng(1)
    for _ in range(5):
        wind.step(7.0, 3, rng)
    np.testing.assert_array_equal(wind.step(7.0, 1, rng), np.zeros((3, 3)))


# ----------------------------------------------------------------- the battery
def test_the_battery_has_twelve_conditions_and_strong_is_the_sweeps_grid():
    conds = heldout.conditions(heldout.WINDS)
    assert len(conds) == 12 and len(set(conds)) == 12
    assert {c[1] for c in conds} == set(hw.BATTERY_SEA_STATES) == {5, 7}
    assert {c[2] for c in conds if c[0] != "strong"} == {13.0}
    caps = {c[2] for c in conds if c[0] == "strong"}
    assert caps == set(hw.FAMILIES["strong"].v_max_mps) and caps <= set(sweep.SWEEP_V_MAX) and min(caps) > 13.0
    assert heldout.conditions(["slow"], [4]) == [("slow", 4, 13.0)]


def battery(run, out, *extra):
    return harlac.main(["eval", str(run), "--wind", "all", "--episodes", "4", "--num-envs", "4", "--no-progress",
                        "--out", str(out), *extra])


def test_the_battery_steps_pybullet_in_every_family(tiny_run, tmp_path, monkeypatch):
    """`eval --wind all` plays 4 episodes of the tiny run in each of the 12 conditions on real
    PyBullet, each under its family's wind (never faster than its V_max), into heldout.csv
    alone; the strong rows are sweep.csv's cells played by the sweep's code."""
    import catch_env as ce

    seen, step = {}, ce.CatchEnv.step

    def recording_step(env, actions):
        out = step(env, actions)
        key = (type(env.wind).__name__, getattr(env.wind, "family", None), env.sigma, env.wind.constants.v_max(3))
        seen[key] = max(seen.get(key, 0.0), float(np.linalg.norm(out[4]["wind"], axis=1).max()))
        return out

    monkeypatch.setattr(ce.CatchEnv, "step", recording_step)
    assert battery(tiny_run, tmp_path) == 0
    monkeypatch.undo()
    assert sorted(os.listdir(tmp_path)) == ["heldout.csv"]
    rows = runs.read_csv(tmp_path / "heldout.csv")
    assert [heldout.condition_key(r) for r in rows] == heldout.conditions(heldout.WINDS)
    for r in rows:
        assert int(r["episodes"]) == 4 and r["checkpoint_step"] == "64" and r["seed"] == "0"
        assert sum(float(r[k]) for k in ("success", "crash", "timeout")) == pytest.approx(1.0)
    classes = {"GustWind": 2, "PrevailingWind": 2, "HalfWind": 4, "StochasticWind": 4}
    assert sorted(k[0] for k in seen) == sorted(c for c, n in classes.items() for _ in range(n))
    assert all(0.0 < fastest <= v_max + 1e-9 for (*_, v_max), fastest in seen.items())
    strong = [r for r in rows if r["wind"] == "strong" and r["sea_state"] == "5" and r["v_max"] == "18.0"]
    (cell,) = sweep.sweep_run(str(tiny_run), [7.0], [18.0], 4, 4, 0)
    assert {k: float(strong[0][k]) for k in ("success", "crash", "timeout")} == {
        k: cell[k] for k in ("success", "crash", "timeout")}


def test_a_rerun_resumes_keeps_and_refuses(tiny_run, tmp_path, capsys, monkeypatch):
    """A Ctrl-C keeps the finished conditions' rows; a rerun plays only the missing ones and
    then nothing; another measurement is refused in one line naming --out and --overwrite,
    which replaces the file."""
    played, play = [], heldout.play_condition

    def stopping(*args, **kw):
        if len(played) == 2 and not stopping.resumed:
            raise KeyboardInterrupt
        played.append(args[1:4])
        return play(*args, **kw)

    stopping.resumed = False
    monkeypatch.setattr(heldout, "play_condition", stopping)
    assert battery(tiny_run, tmp_path, "--sea-states", "5") == 130
    assert [heldout.condition_key(r) for r in runs.read_csv(tmp_path / "heldout.csv")] == played
    stopping.resumed = True
    assert battery(tiny_run, tmp_path, "--sea-states", "5") == 0
    assert played == heldout.conditions(heldout.WINDS, [5])  # each played once
    before = (tmp_path / "heldout.csv").read_bytes()
    capsys.readouterr()
    assert battery(tiny_run, tmp_path, "--sea-states", "5") == 0
    assert "nothing played" in capsys.readouterr().out and len(played) == 6
    with pytest.raises(SystemExit) as stop:
        battery(tiny_run, tmp_path, "--sea-states", "5", "--episodes", "8")
    err = capsys.readouterr().err.strip().splitlines()
    assert stop.value.code == 1 and len(err) == 1 and "another --out, or --overwrite" in err[0]
    assert (tmp_path / "heldout.csv").read_bytes() == before
    monkeypatch.undo()
    assert battery(tiny_run, tmp_path, "--wind", "slow", "--sea-states", "5", "--episodes", "8", "--overwrite") == 0
    assert [(r["wind"], r["episodes"]) for r in runs.read_csv(tmp_path / "heldout.csv")] == [("slow", "8")]


@pytest.mark.parametrize("wind, message", [(["dr", "slow"], "argument --wind: dr (eval.csv)"),
                                           (["gust"], "argument --wind: invalid choice: 'gust'")])
def test_bad_winds_are_one_line_errors_naming_the_flag(wind, message, capsys):
    with pytest.raises(SystemExit) as stop:
        harlac.main(["eval", "--policy", "scripted", "--wind", *wind])
    err = capsys.readouterr().err.strip().splitlines()
    assert stop.value.code == 2 and len(err) == 1 and message in err[0], err


REFERENCE = """
import numpy as np
import evaluation, scripted
from wind import AdversarialWind, StochasticWind
rows = evaluation.evaluate(scripted.scripted_policy, [5], 8, 4, 0, progress=False)
rng, adv, dr, winds = np.random.default_rng(0), AdversarialWind(4, decision_steps=3), StochasticWind(4), []
for t in range(60):
    winds.append([adv.step(rng.uniform(-1, 1, (4, 3)), 7.0, 2 + t % 2, rng).tolist(), dr.step(7.0, 3, rng).tolist()])
"""
ALONE = REFERENCE + """
import json, sys
assert not {"heldout", "heldout_winds"} & set(sys.modules), "the reference must not load the battery"
print(json.dumps({"rows": rows, "winds": winds}))
"""


def test_the_evaluation_and_training_winds_are_unchanged_by_the_battery(tiny_run, tmp_path):
    """The paper's evaluation (scripted Team A, sea state 5, seed 0) and the training winds
    (adversarial and DR, 60 steps) give the same numbers in a process that never loads the
    battery and here, after the battery has played every family."""
    assert battery(tiny_run, tmp_path, "--sea-states", "5", "--episodes", "1") == 0
    done = subprocess.run([sys.executable, "-c", ALONE], cwd=ROOT, capture_output=True, text=True, check=True)
    scope = {}
    exec(REFERENCE, scope)
    assert done.stdout.strip().splitlines()[-1] == json.dumps({"rows": scope["rows"], "winds": scope["winds"]})
