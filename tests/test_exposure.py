"""Sec. 5.1's open question: the exposure histograms of what Team A was exposed to."""

import numpy as np
from hypothesis import example, given
from hypothesis import strategies as st

import catch_env as ce
import control
import exposure as ex

SEEDS = st.integers(0, 2**32 - 1)


@given(st.lists(st.floats(-10, 30, allow_nan=False), min_size=1, max_size=200))
def test_bin_counts_keeps_every_value_and_matches_numpy_inside(values):
    """Every value is counted once; inside [low, high) the bins are numpy's; outside values
    land in the end bins."""
    x = np.array(values)
    counts = ex.bin_counts(x, 0.0, 20.0, 40)
    assert counts.sum() == len(x)
    inside = x[(x >= 0) & (x < 20)]
    ref, _ = np.histogram(inside, bins=40, range=(0.0, 20.0))
    want = ref.copy()
    want[0] += int((x < 0).sum())
    want[-1] += int((x >= 20).sum())
    # np.histogram's edges are computed by linspace; values on an edge may fall either side
    assert np.abs(counts - want).sum() <= 2 * int(np.isin(inside, np.linspace(0, 20, 41)).sum())


@given(st.floats(0.0, np.pi), st.floats(0.1, 20.0), st.floats(0.1, 3.0), SEEDS)
@example(np.pi, 5.0, 1.0, 0)  # a reversal
@example(0.0, 5.0, 1.0, 0)  # no turn
def test_wind_turn_rate_is_the_rotation_angle_over_dt(angle, speed, ratio, seed):
    """A wind vector rotated by ``angle`` about any axis perpendicular to it (and rescaled:
    the rate depends on direction only) turns at angle / dt."""
    rng = np.random.default_rng(seed)
    w = rng.normal(size=3)
    w *= speed / np.linalg.norm(w)
    axis = np.cross(w, rng.normal(size=3))
    axis /= np.linalg.norm(axis)
    u = w / speed
    turned = speed * ratio * (np.cos(angle) * u + np.sin(angle) * np.cross(axis, u))
    rate = ex.wind_turn_rate(w[None], turned[None], 0.02)
    np.testing.assert_allclose(rate, [angle / 0.02], atol=2e-6 / 0.02)


def test_wind_turn_rate_is_undefined_in_calm():
    w = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    rate = ex.wind_turn_rate(w, w[[1, 0, 2]], 0.02)
    assert np.isnan(rate).all()


def test_histogram_quantile_matches_the_sample_quantile():
    x = np.random.default_rng(0).gamma(2.0, 1.0, 100_000)
    counts = ex.bin_counts(x, 0.0, 20.0, 2000)
    low = np.linspace(0.0, 20.0, 2001)
    for q in (0.05, 0.5, 0.95):
        got = ex.histogram_quantile(low[:-1], low[1:], counts, q)
        assert abs(got - np.quantile(x, q)) < 0.011
    assert np.isnan(ex.histogram_quantile(low[:-1], low[1:], 0 * counts, 0.5))


def test_exposure_of_real_env_steps(tmp_path):
    """Stepping a stage-2 env: speed, force, distance and tilt count every env step; the
    turn rate counts the steps at least TURN_WINDOW_STEPS into an episode, and equals the
    angle to the wind of that many steps before; the tilt is the angle of the observed
    attitude's body z axis from up; state_dict and the CSV give the same counts back."""
    n, steps, w = 8, 80, ex.TURN_WINDOW_STEPS
    env = ce.CatchEnv(n, stage=2, method="dr", seed=3, sigma=4.0)
    exp = ex.Exposure(ce.CONTROL_DT_S)
    rng = np.random.default_rng(0)
    env.reset()
    winds, starts, turns = [], np.zeros(n, dtype=int), []  # starts: the step each episode began
    try:
        for t in range(steps):
            actions = {k: rng.uniform(-1, 1, (n, d)) for k, d in ce.ACT_DIMS.items()}
            _, _, _, _, info = env.step(actions)
            exp.record("stage 2", info)
            R = control.quat_to_matrix(info["final_obs"]["drone"][:, ce.DRONE_OBS["quat"]])  # before any reset
            np.testing.assert_allclose(info["tilt_rad"], np.arccos(np.clip(R[:, 2, 2], -1, 1)), atol=1e-6)
            winds.append(info["wind"])
            for i in range(n):
                if t - starts[i] >= w:
                    turns.append(ex.wind_turn_rate(winds[t - w][i], info["wind"][i], w * ce.CONTROL_DT_S))
            ended = info["success"] | info["crash"] | info["timeout"] | info["nonfinite"]
            starts[ended] = t + 1
    finally:
        env.close()
    total = {q: int(exp.counts[("stage 2", q)].sum()) for q in ex.EXPOSURE_BINS}
    assert total["wind_speed_mps"] == total["wind_force_n"] == total["distance_m"] == total["tilt_rad"] == n * steps
    assert 0 < total["wind_turn_rate_radps"] == len(turns)  # the DR wind never calms to exactly 0
    np.testing.assert_array_equal(exp.counts[("stage 2", "wind_turn_rate_radps")],
                                  ex.bin_counts(np.array(turns), *ex.EXPOSURE_BINS["wind_turn_rate_radps"]))
    again = ex.Exposure(ce.CONTROL_DT_S)
    again.load_state_dict(exp.state_dict())
    path = str(tmp_path / "exposure.csv")
    again.write_csv(path)
    table = ex.read_exposure_csv(path)
    for key, counts in exp.counts.items():
        np.testing.assert_array_equal(table[key][2], counts)


def test_exposure_counts_only_the_masked_envs():
    info = {"wind": np.ones((4, 3)), "wind_force": np.ones((4, 3)), "distance": np.full(4, 0.5),
            "tilt_rad": np.zeros(4), **{k: np.zeros(4, dtype=bool) for k in ("success", "crash", "timeout", "nonfinite")}}
    exp = ex.Exposure(0.02)
    exp.record("sea state 4", info, np.array([True, False, True, False]))
    assert exp.counts[("sea state 4", "distance_m")].sum() == 2


def test_exposure_counts_do_not_depend_on_when_the_steps_are_binned():
    """The kept steps are turned into values in batches (``FLUSH_STEPS``); binning every step
    at once, every 7 steps or at the default gives the same counts, across a change of group,
    a restart of the episodes, masks, and episodes ending mid-batch."""
    n, steps = 8, 300
    env = ce.CatchEnv(n, stage=2, method="dr", seed=4, sigma=4.0)
    exposures = [ex.Exposure(ce.CONTROL_DT_S) for _ in range(3)]
    exposures[0].FLUSH_STEPS, exposures[1].FLUSH_STEPS = 1, 7
    rng = np.random.default_rng(2)
    env.reset()
    ended = 0
    try:
        for t in range(steps):
            _, _, _, _, info = env.step({k: rng.uniform(-1, 1, (n, d)) for k, d in ce.ACT_DIMS.items()})
            ended += int((info["success"] | info["crash"] | info["timeout"]).sum())
            counted = rng.random(n) < 0.8 if t % 2 else None
            for e in exposures:
                e.record("stage 2" if t < 150 else "sea state 4", info, counted)
                if t == 200:
                    e.new_episodes()
    finally:
        env.close()
    assert ended > 0  # episodes ended inside the batches
    first = exposures[0].counts
    assert {g for g, _ in first} == {"stage 2", "sea state 4"}
    for e in exposures[1:]:
        assert e.counts.keys() == first.keys()
        for key, counts in first.items():
            np.testing.assert_array_equal(e.counts[key], counts)
