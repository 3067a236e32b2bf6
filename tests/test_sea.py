"""Tests of sea.py: Sec. 3.2 "Wind-Wave Coupling" and DESIGN 6.

Layers: property tests of each equation against closed forms (Pierson-Moskowitz peak and m0,
the sum-of-sines variance and bound, the filter's step response), then the Sea class against
a plain per-environment loop over the pure functions.
"""

import warnings

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import sea

U = st.floats(2.0, 25.0)
SEEDS = st.integers(0, 2 ** 32 - 1)
ALL_ON = np.ones(5)


def random_phases(rng, n):
    return rng.uniform(0.0, 2.0 * np.pi, (n, 5, 8))


def test_constants_match_the_paper():
    """Sec. 3.2: 8 components on [0.4, 3.0] rad/s, k_i = omega_i^2 / g, c and c_rot as printed."""
    assert sea.FREQUENCIES.shape == (8,)
    assert sea.FREQUENCIES[0] == 0.4 and sea.FREQUENCIES[-1] == 3.0
    np.testing.assert_allclose(np.diff(sea.FREQUENCIES), 2.6 / 7, rtol=1e-12)
    assert sea.D_OMEGA == pytest.approx(2.6 / 7, rel=1e-12)
    np.testing.assert_allclose(sea.WAVE_NUMBERS, sea.FREQUENCIES ** 2 / 9.81, rtol=1e-15)
    np.testing.assert_allclose(sea.DOF_COEFFS[:3], np.array([[0.2], [0.1], [1.0]]) * np.ones(8))
    np.testing.assert_allclose(sea.DOF_COEFFS[3:], np.array([[0.5], [1.0]]) * sea.WAVE_NUMBERS)
    assert sea.DOF_NAMES == ("surge", "sway", "heave", "roll", "pitch")


@given(U)
@example(2.0)
@example(25.0)
def test_pm_peak_at_closed_form(u):
    """DESIGN 6: the PM spectrum peaks at omega_p = (4 beta / 5)^(1/4) g / U = 0.877 g / U."""
    omega_p = (4 * 0.74 / 5) ** 0.25 * 9.81 / u
    omega = np.linspace(0.5 * omega_p, 2.0 * omega_p, 100_001)
    peak = omega[np.argmax(sea.pierson_moskowitz(omega, u))]
    assert abs(peak - omega_p) <= omega[1] - omega[0]


@given(U)
def test_pm_integral_is_m0(u):
    """DESIGN 6: the zeroth moment is m0 = alpha g^2 / (4 beta (g/U)^4) = 0.0081 U^4 / (4 0.74 g^2)."""
    m0 = 0.0081 * u ** 4 / (4 * 0.74 * 9.81 ** 2)
    omega_p = 0.877 * 9.81 / u
    omega = np.geomspace(0.05 * omega_p, 100.0 * omega_p, 20_001)  # tails beyond are < 1e-7 of m0
    assert np.trapezoid(sea.pierson_moskowitz(omega, u), omega) == pytest.approx(m0, rel=1e-5)


@given(st.lists(st.floats(0.0, 30.0), min_size=1, max_size=6))
@example([0.0, 7.0])
def test_amplitudes_carry_the_sampled_energy(us):
    """Sec. 3.2: A_i = sqrt(2 S(omega_i) dw), so sum A_i^2 / 2 = sum S(omega_i) dw (the 8-term m0)."""
    u = np.array(us)
    a = sea.wave_amplitudes(u)
    assert a.shape == (u.size, 8)
    expected = np.sum(sea.pierson_moskowitz(sea.FREQUENCIES, u[:, None]) * sea.D_OMEGA, axis=1)
    # atol 1e-300: at tiny U the energy is subnormal, where float64 has no relative precision
    np.testing.assert_allclose(np.sum(a ** 2 / 2, axis=1), expected, rtol=1e-12, atol=1e-300)


def test_pm_is_exactly_zero_in_a_calm_sea_without_warnings():
    """Sec. 3.2: U = 0 (no wind yet) has no waves: S = 0 exactly, and no floating-point warning.

    Every error numpy warns about by default (divide, overflow, invalid) is turned into an exception;
    underflow to 0 is numpy's silent default and here the correct limit of exp(-huge).
    """
    u = np.array([0.0, 5e-324, 1e-300, 1e-3, 10.0])
    with warnings.catch_warnings(), np.errstate(divide="raise", over="raise", invalid="raise"):
        warnings.simplefilter("error")
        s = sea.pierson_moskowitz(sea.FREQUENCIES[None, :], u[:, None])
        a = sea.wave_amplitudes(u)
    assert np.array_equal(s[:4], np.zeros((4, 8))) and not np.signbit(s).any()
    assert np.array_equal(a[0], np.zeros(8)) and np.all(s[4] > 0)


def test_pm_rejects_bad_inputs():
    """Sec. 3.2: U is a filtered wind speed (>= 0) and omega a positive frequency."""
    with pytest.raises(ValueError, match="U >= 0"):
        sea.pierson_moskowitz(1.0, -1.0)
    with pytest.raises(ValueError, match="omega > 0"):
        sea.pierson_moskowitz(0.0, 5.0)


@given(st.floats(0.5, 25.0), SEEDS)
@example(0.5859375, 0)  # variances of ~1e-316 m^2: subnormal, so compared with an absolute tolerance
def test_motion_variance_is_half_the_squared_amplitudes(u, seed):
    """Sec. 3.2: the time-averaged variance of delta_d is sum_i (c_{d,i} A_i)^2 / 2 in every DOF.

    All omega_i are integer multiples of 0.2/7 rad/s (14, 27, ..., 105), so the motion has
    period 70 pi s, and a uniform grid of 4096 points over one period averages sin^2 to 1/2
    and every cross term to 0 exactly: the oracle is exact, not a long-run limit.
    """
    period = 2 * np.pi / (0.2 / 7)
    assert np.allclose(sea.FREQUENCIES / (0.2 / 7), np.round(sea.FREQUENCIES / (0.2 / 7)), atol=1e-9)
    m = 4096
    t = np.arange(m) * period / m  # (M,)
    amp = np.repeat(sea.wave_amplitudes(np.array([u])), m, axis=0)  # (M, 8): one env seen at M times
    phases = np.repeat(random_phases(np.random.default_rng(seed), 1), m, axis=0)  # (M, 5, 8)
    x = sea.platform_motion(t, amp, phases, ALL_ON)  # (M, 5)
    expected = np.sum((sea.DOF_COEFFS * amp[0]) ** 2, axis=1) / 2  # (5,)
    np.testing.assert_allclose(x.mean(axis=0), 0.0, atol=1e-12 * np.sqrt(expected.max()))
    np.testing.assert_allclose(x.var(axis=0), expected, rtol=1e-9, atol=1e-30)


@given(st.lists(st.floats(0.0, 30.0), min_size=1, max_size=5), st.floats(-1e4, 1e4), SEEDS)
def test_motion_is_bounded_by_the_amplitude_sum(us, t, seed):
    """Sec. 3.2: |delta_d(t)| <= sum_i c_{d,i} A_i, at any t."""
    u = np.array(us)
    amp = sea.wave_amplitudes(u)
    phases = random_phases(np.random.default_rng(seed), u.size)
    bound = sea.DOF_COEFFS * amp[:, None, :]  # (N, 5, 8)
    x = sea.platform_motion(t, amp, phases, ALL_ON)
    assert np.all(np.abs(x) <= bound.sum(-1) * (1 + 1e-12))


@given(st.lists(st.sampled_from([0, 1]), min_size=5, max_size=5), st.floats(0.0, 100.0), SEEDS)
@example([1, 1, 0, 1, 0], 0.0, 0)
@example([0, 0, 0, 0, 0], 3.0, 1)
def test_gated_dofs_are_exactly_positive_zero(gates, t, seed):
    """Sec. 3.2 / DESIGN 6: a gated DOF is exactly 0.0, bit for bit: no -0.0 and no NaN leaking in.

    The phases are pi + 0.1, so every sine term starts negative (a gate applied by product would give -0.0),
    and a NaN amplitude is planted in one env.
    """
    rng = np.random.default_rng(seed)
    amp = sea.wave_amplitudes(rng.uniform(1.0, 20.0, 4))
    amp[3, 2] = np.nan
    phases = np.full((4, 5, 8), np.pi + 0.1) if t == 0.0 else random_phases(rng, 4)
    gated = np.array(gates) == 0
    for gate_arg in (np.array(gates), np.tile(gates, (4, 1))):
        x = sea.platform_motion(t, amp, phases, gate_arg)
        assert np.array_equal(x[:, gated], np.zeros((4, gated.sum())))
        assert not np.signbit(x[:, gated]).any()
        assert np.all(np.isfinite(x[:3]))


def test_gates_can_differ_per_env():
    """Sec. 3.2: gates of shape (N, 5) switch DOFs per environment."""
    rng = np.random.default_rng(3)
    amp, phases = sea.wave_amplitudes(np.array([8.0, 8.0])), random_phases(rng, 1).repeat(2, axis=0)
    x = sea.platform_motion(1.3, amp, phases, np.array([[1, 1, 1, 1, 1], [1, 0, 1, 0, 1]]))
    np.testing.assert_array_equal(x[1], x[0] * np.array([1, 0, 1, 0, 1]))
    assert np.all(x[0] != 0)


def test_motion_rejects_wrong_shapes():
    """STYLE 6: shape mistakes raise a ValueError that says what was expected."""
    amp, phases = np.zeros((2, 8)), np.zeros((2, 5, 8))
    with pytest.raises(ValueError, match="phases"):
        sea.platform_motion(0.0, amp, np.zeros((2, 8)), ALL_ON)
    with pytest.raises(ValueError, match="one time per environment"):
        sea.platform_motion(np.zeros(3), amp, phases, ALL_ON)
    with pytest.raises(ValueError, match="stage_gates"):
        sea.platform_motion(0.0, amp, phases, np.full(5, 0.5))


@given(st.floats(-30.0, 30.0), st.floats(1e-3, 1.0))
def test_sea_filter_fixed_point_is_the_wind_speed(w, dt):
    """Sec. 3.2: U = |w| is the fixed point of U <- a U + (1 - a) |w|."""
    u = np.array([abs(w)])
    np.testing.assert_allclose(sea.sea_state_step(u, np.array([w]), dt), abs(w), rtol=1e-14, atol=1e-14)


@given(st.floats(0.0, 30.0), st.floats(1e-3, 0.2), st.integers(1, 400))
@example(10.0, 0.02, 25)
def test_sea_filter_step_response(w, dt, n):
    """Sec. 3.2: from U = 0 under constant wind w, U_n = |w| (1 - a^n), a = exp(-dt / 0.5 s)."""
    a = np.exp(-dt / 0.5)
    u = np.zeros(2)
    for _ in range(n):
        u = sea.sea_state_step(u, np.array([w, -w]), dt)
    np.testing.assert_allclose(u, w * (1 - a ** n), rtol=1e-10, atol=1e-12)


def test_stage_gates_follow_table_1():
    """Table 1 / DESIGN 6: ocean effects only in stage 3, so all 5 DOFs are gated to 0 in stages 0-2."""
    for stage in range(3):
        assert np.array_equal(sea.stage_gates(stage), np.zeros(5))
    assert np.array_equal(sea.stage_gates(3), np.ones(5))
    for bad in (-1, 4, 2.0, True):
        with pytest.raises(ValueError, match="stage must be an int"):
            sea.stage_gates(bad)


def test_sea_is_calm_before_stage_3_and_moves_in_stage_3():
    """Table 1: stages 0-2 have no deck motion at all; stage 3 moves once U has risen; U rises in every stage."""
    rng = np.random.default_rng(0)
    for stage in range(4):
        s = sea.Sea(4)
        s.reset(np.arange(4), rng)
        for k in range(100):  # 2 s = 4 tau_sea
            x = s.step(np.full(4, 12.0), k * 0.02, stage)
        assert s.u == pytest.approx(12.0 * (1 - np.exp(-0.04) ** 100))
        if stage < 3:
            assert np.array_equal(x, np.zeros((4, 5)))
        else:
            assert np.all(x != 0)


def test_reset_redraws_phases_only_for_the_given_envs():
    """Sec. 3.2: random phases per environment, drawn at reset with rng.uniform(0, 2 pi, (k, 5, 8))."""
    s = sea.Sea(5)
    s.reset(np.arange(5), np.random.default_rng(1))
    s.step(np.full(5, 9.0), 0.0, 3)
    before_phases, before_u = s.phases.copy(), s.u.copy()
    s.reset(np.array([1, 3]), np.random.default_rng(2))
    np.testing.assert_array_equal(s.phases[1:4:2], np.random.default_rng(2).uniform(0, 2 * np.pi, (2, 5, 8)))
    np.testing.assert_array_equal(s.phases[[0, 2, 4]], before_phases[[0, 2, 4]])
    np.testing.assert_array_equal(s.u, before_u * np.array([1, 0, 1, 0, 1]))
    middle = s.phases.copy()
    s.reset(np.array([True, False, False, False, False]), np.random.default_rng(4))
    np.testing.assert_array_equal(s.phases[0], np.random.default_rng(4).uniform(0, 2 * np.pi, (5, 8)))
    np.testing.assert_array_equal(s.phases[1:], middle[1:])
    assert np.all((s.phases >= 0) & (s.phases < 2 * np.pi))
    with pytest.raises(ValueError, match="bool env_ids mask"):
        s.reset(np.array([True, False]), np.random.default_rng(0))


def test_sea_step_rejects_wind_vectors():
    """STYLE 6: a (N, 3) wind vector instead of a speed raises with the fix in the message."""
    with pytest.raises(ValueError, match="np.linalg.norm"):
        sea.Sea(2).step(np.zeros((2, 3)), 0.0, 3)


@settings(max_examples=25)  # each example runs 20 steps of a per-env loop
@given(SEEDS, st.integers(1, 6))
def test_batched_sea_equals_a_loop_over_envs(seed, n):
    """DESIGN / STYLE 7: the batched Sea equals a plain per-env loop over the pure functions."""
    rng = np.random.default_rng(seed)
    s = sea.Sea(n)
    s.reset(np.arange(n), np.random.default_rng(seed))
    u_loop = np.zeros(n)
    phases = s.phases.copy()
    t0 = rng.uniform(0.0, 5.0, n)
    for k in range(20):
        stage = 3 if k >= 5 else 2
        wind = rng.uniform(0.0, 15.0, n)
        x = s.step(wind, t0 + 0.02 * k, stage)
        for i in range(n):
            u_loop[i] = sea.sea_state_step(u_loop[i:i + 1], wind[i:i + 1], 0.02)[0]
            amp = sea.wave_amplitudes(u_loop[i:i + 1])
            gates = sea.stage_gates(stage)
            np.testing.assert_allclose(x[i], sea.platform_motion(t0[i] + 0.02 * k, amp, phases[i:i + 1], gates)[0],
                                       rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(s.u, u_loop, rtol=1e-15)
