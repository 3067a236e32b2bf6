"""Tests of wind.py: Sec. 3.2 "Adversarial model", Appendix A and the DR wind of Sec. 4.1.

Three kinds: property tests of each equation (hypothesis), seeded statistical tests of the
Dryden processes with tolerances derived from the sample size, and differential tests of
the batched classes against a plain loop over environments of the pure functions.
"""

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from wind import (
    AIR_DENSITY_KGPM3,
    WIND,
    AdversarialWind,
    StochasticWind,
    WindConstants,
    clamp_magnitude,
    dr_component_sigma,
    dr_stationary_variance,
    drag_force,
    dryden_alpha,
    dryden_stationary_variance,
    dryden_step,
    mean_wind_step,
    target_wind,
)

EPS = np.finfo(float).eps


def norm(v):
    """Row norms of (N, 3) -> (N,); hypot, so that hypothesis's tiny speeds do not underflow."""
    return np.hypot.reduce(v, axis=-1)


def batch(elements, max_envs=8):
    """(N, 3) float arrays, N in 1..max_envs."""
    return arrays(float, st.tuples(st.integers(1, max_envs), st.just(3)), elements=elements)


speeds = st.floats(-1e3, 1e3)  # wind or body velocity components, m/s
v_maxes = st.one_of(st.just(0.0), st.floats(1e-3, 100.0))  # V_max, m/s


# --- constants -----------------------------------------------------------------------------

def test_constants_derived_values():
    """Sec. 3.2: tau = L / V and alpha = V dt / L are derived from L, V, dt; V_max per stage."""
    assert WIND.tau_s == pytest.approx(4.0)
    assert WIND.alpha_dryden == pytest.approx(5.0 * 0.02 / 20.0)
    assert WIND.alpha_slow == pytest.approx(WIND.alpha_dryden / 2.0)
    assert WIND.alpha_fast == pytest.approx(WIND.alpha_dryden * 5.0)
    assert [WIND.v_max(s) for s in range(4)] == [0.0, 0.0, 10.0, 13.0]
    for bad in (-1, 4, 2.0):
        with pytest.raises(ValueError, match="stage"):
            WIND.v_max(bad)


def test_fast_process_keeps_alpha_below_one():
    """DESIGN 5: the DR wind's fast process (L_fast = 0.2 L) keeps alpha_d < 1."""
    assert 0.0 < WIND.alpha_fast < 1.0


@given(st.floats(1e-3, 0.5))
@example(0.5)  # alpha_fast = 5 * 0.02 / (0.5 * 0.2) = 1.0 exactly: the boundary is excluded
def test_too_short_length_scale_raises(length_scale_m):
    """Sec. 3.2 recursion: alpha = V dt / L >= 1 (here L_fast = 0.2 L <= V dt) is refused."""
    with pytest.raises(ValueError, match="length scale"):
        WindConstants(length_scale_m=length_scale_m)


def test_dryden_alpha_range():
    """Sec. 3.2, Step 2: alpha_dryden = V dt / L, refused outside (0, 1]."""
    assert dryden_alpha(5.0, 0.02, 20.0) == pytest.approx(0.005)
    for v, dt, length in ((5.0, 0.02, 0.05), (0.0, 0.02, 20.0), (5.0, 0.02, 0.0)):
        with pytest.raises(ValueError):
            dryden_alpha(v, dt, length)


# --- target wind ---------------------------------------------------------------------------

@given(batch(st.floats(allow_nan=False)), st.floats(1e-3, 100.0))
@example(np.array([[1.0, -1.0, np.inf]]), 13.0)  # saturated axes
def test_target_wind_bounded_odd_saturating(action, v_max):
    """Sec. 3.2: w_target = V_max tanh(clip(a, -1, 1)) is strictly inside (-V_max, V_max)
    per axis, odd in a, and saturates at V_max tanh(1) beyond the clip."""
    w = target_wind(action, v_max)
    assert np.all(np.abs(w) < v_max)
    np.testing.assert_array_equal(target_wind(-action, v_max), -w)
    saturated = np.abs(action) >= 1.0
    np.testing.assert_array_equal(np.abs(w[saturated]), v_max * np.tanh(1.0))


def test_target_wind_zero_at_zero():
    """Sec. 3.2: a zero action asks for no wind."""
    np.testing.assert_array_equal(target_wind(np.zeros((4, 3)), 13.0), np.zeros((4, 3)))


# --- mean wind -----------------------------------------------------------------------------

@given(batch(st.floats(-20.0, 20.0)), st.integers(1, 300), st.floats(1e-3, 0.1),
       st.floats(0.1, 10.0))
def test_mean_wind_step_response(target, n, dt, tau):
    """Sec. 3.2, Step 1: without the a_max clamp the mean wind is a first-order low-pass
    filter; from mu = 0 under a constant target T, mu_n = T (1 - a^n), a = exp(-dt / tau)."""
    mu = np.zeros_like(target)
    for _ in range(n):
        mu = mean_wind_step(mu, target, dt, tau, a_max=1e12)
    np.testing.assert_allclose(mu, target * (1.0 - np.exp(-dt / tau) ** n), rtol=1e-10, atol=1e-12)


@given(batch(st.floats(-20.0, 20.0)), st.floats(1e-3, 0.1), st.floats(0.1, 10.0),
       st.floats(0.01, 50.0))
def test_mean_wind_fixed_point(mu, dt, tau, a_max):
    """Sec. 3.2, Step 1: a mean wind that equals its target stays there."""
    np.testing.assert_allclose(mean_wind_step(mu, mu, dt, tau, a_max), mu, rtol=4 * EPS, atol=0)


@given(batch(st.floats(-20.0, 20.0)), batch(st.floats(-20.0, 20.0)), st.floats(1e-3, 0.1),
       st.floats(0.05, 10.0), st.floats(0.01, 50.0))
def test_mean_wind_change_bounded(mu, target, dt, tau, a_max):
    """Appendix A, step 1: the per-axis change of mu never exceeds a_max dt, and where the
    EMA asks for more, the change is exactly +-a_max dt in the EMA's direction."""
    target = np.resize(target, mu.shape)
    change = mean_wind_step(mu, target, dt, tau, a_max) - mu
    slack = 8 * EPS * 20.0  # rounding of mu + delta - mu for |mu| <= 20 m/s
    assert np.all(np.abs(change) <= a_max * dt + slack)
    a = np.exp(-dt / tau)
    wanted = (a * mu + (1.0 - a) * target) - mu
    clamped = np.abs(wanted) > a_max * dt + slack
    np.testing.assert_allclose(change[clamped], np.sign(wanted[clamped]) * a_max * dt, atol=slack)


# --- Dryden turbulence ---------------------------------------------------------------------

@given(batch(st.floats(-50.0, 50.0)), st.floats(1e-4, 1.0), st.integers(0, 200),
       st.integers(0, 2**32 - 1))
def test_dryden_noise_free_decay(x0, alpha, t, seed):
    """Sec. 3.2, Step 2: with sigma = 0 the recursion is x_t = (1 - alpha)^t x_0, whatever
    the noise (oracle: repeated multiplication)."""
    noise = np.random.default_rng(seed).standard_normal((t,) + x0.shape)
    x, oracle = x0, x0.copy()
    for k in range(t):
        x = dryden_step(x, noise[k], 0.0, alpha)
        oracle = oracle * (1.0 - alpha)
    np.testing.assert_allclose(x, oracle, rtol=1e-12, atol=0)


def test_dryden_rejects_negative_sigma():
    """Sec. 3.2: sigma is a standard deviation; a negative one is a caller's bug."""
    with pytest.raises(ValueError, match="sigma"):
        dryden_step(np.zeros((1, 3)), np.zeros((1, 3)), -1.0, 0.1)


def ar1_effective_samples(n, rho):
    """Effective number of independent samples for the variance of an AR(1) series of n
    samples with lag-1 correlation rho.

    For x_t = rho x_{t-1} + e of variance s^2, Var(mean of x^2) = (2 s^4 / n) sum_k rho^(2|k|)
    = (2 s^4 / n) (1 + rho^2) / (1 - rho^2), which reads as n_eff = n (1 - rho^2) / (1 + rho^2)
    and SE(variance) / variance = sqrt(2 / n_eff). (The mean's n (1 - rho) / (1 + rho) is
    about half as large for rho near 1, so it would widen the tolerance.)
    """
    return n * (1.0 - rho**2) / (1.0 + rho**2)


def ar1_autocorrelation_se(n, rho, k):
    """Standard error of the lag-k sample autocorrelation of an AR(1) series (Bartlett):
    Var(r_k) = [(1 + rho^2)(1 - rho^(2k)) / (1 - rho^2) - 2 k rho^(2k)] / n; for k = 1 it is
    (1 - rho^2) / n, much less than the 1 / n_eff bound of large lags."""
    r2k = rho ** (2 * k)
    return np.sqrt(((1.0 + rho**2) * (1.0 - r2k) / (1.0 - rho**2) - 2.0 * k * r2k) / n)


@pytest.mark.parametrize("alpha", [WIND.alpha_fast, 0.1, 0.5])
def test_dryden_stationary_variance_and_autocorrelation(alpha):
    """DESIGN 5 on the Sec. 3.2 recursion: per-axis stationary variance
    sigma^2 / (1 - alpha/2) and lag-k autocorrelation (1 - alpha)^k, each within 5 standard
    errors of a seeded 64 env x 20k step run (n_eff >= 32k; the correlation time 1/alpha is
    at most 40 steps, 500 times shorter than the run)."""
    n_envs, n_steps, sigma = 64, 20_000, 1.5
    rng = np.random.default_rng(2024)
    x = np.zeros((n_envs, 3))
    for _ in range(int(10 / alpha)):  # burn-in: the start's memory decays as (1 - alpha)^t
        x = dryden_step(x, rng.standard_normal(x.shape), sigma, alpha)
    xs = np.empty((n_steps, n_envs, 3))  # (T, N, 3)
    for t in range(n_steps):
        x = dryden_step(x, rng.standard_normal(x.shape), sigma, alpha)
        xs[t] = x
    n, rho = n_steps * n_envs, 1.0 - alpha  # independent envs pool into one long sample
    var = dryden_stationary_variance(sigma, alpha)
    var_tol = 5.0 * var * np.sqrt(2.0 / ar1_effective_samples(n, rho))
    if alpha >= 0.1:  # the run resolves the (1 - alpha/2) factor, not only sigma^2
        assert abs(var - sigma**2) > var_tol
    measured_var = np.mean(xs**2, axis=(0, 1))  # (3,) the process has zero mean
    np.testing.assert_allclose(measured_var, var, rtol=0, atol=var_tol)
    for k in sorted({1, 5, round(1 / alpha)}):
        r_k = np.mean(xs[k:] * xs[:-k], axis=(0, 1)) / measured_var  # (3,)
        r_k_tol = 5.0 * ar1_autocorrelation_se(n, rho, k)
        np.testing.assert_allclose(r_k, rho**k, rtol=0, atol=r_k_tol)


# --- magnitude clamp -----------------------------------------------------------------------

@given(batch(speeds), v_maxes)
@example(np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [6.0, 8.0, 0.0]]), 5.0)  # zero, on, above
def test_clamp_magnitude_properties(v, v_max):
    """Sec. 3.2: the summed wind is clamped to |v| <= V_max: the norm is bounded, rows inside
    are unchanged bit for bit, rows outside land on V_max along their own direction, and
    clamping twice changes nothing more."""
    out = clamp_magnitude(v, v_max)
    norm_in, norm_out = norm(v), norm(out)
    assert np.all(norm_out <= v_max * (1.0 + 1e-12))
    inside = norm_in < v_max * (1.0 - 1e-12)
    np.testing.assert_array_equal(out[inside], v[inside])
    outside = norm_in > v_max * (1.0 + 1e-12)
    np.testing.assert_allclose(norm_out[outside], v_max, rtol=1e-12)
    cross = norm(np.cross(out, v))
    assert np.all(cross <= 1e-12 * norm_in * norm_out)
    assert np.all(np.einsum("ij,ij->i", out, v) >= 0.0)
    np.testing.assert_allclose(clamp_magnitude(out, v_max), out, rtol=1e-12, atol=0)


@given(batch(st.floats(-1e3, 1e3)))
@example(np.array([[5e-324, 0.0, 0.0]]))  # the smallest positive double
def test_clamp_to_zero_gives_zeros(v):
    """Sec. 3.2 with Appendix A's calm stages: V_max = 0 leaves no wind at all."""
    np.testing.assert_array_equal(clamp_magnitude(v, 0.0), np.zeros_like(v))


# --- DR wind -------------------------------------------------------------------------------

def test_dr_wind_variances_add():
    """Sec. 4.1: the DR wind is two independent Dryden processes of intensity sigma / sqrt(2)
    with L_slow = 2 L and L_fast = 0.2 L, so its per-axis variance is the sum of theirs.

    A short L = 2 m (alpha_slow = 0.025, alpha_fast = 0.25) lets a 256 env x 10k step run
    resolve both (1 - alpha/2) factors; V_max is huge so that the clamp never acts. The sum's
    autocorrelation w_s rho_s^k + w_f rho_f^k is at most rho_s^k, so the slow process's
    n_eff bounds the standard error."""
    constants = replace(WIND, length_scale_m=2.0, v_max_mps=(0.0, 0.0, 1e9, 1e9))
    n_envs, n_steps, sigma = 256, 10_000, 7.0
    wind, rng = StochasticWind(n_envs, constants), np.random.default_rng(5)
    for _ in range(int(10 / constants.alpha_slow)):  # burn-in from the zero state
        wind.step(sigma, 3, rng)
    sum_sq = np.zeros(3)
    for _ in range(n_steps):
        sum_sq += np.sum(wind.step(sigma, 3, rng) ** 2, axis=0)
    a_slow, a_fast = constants.alpha_slow, constants.alpha_fast
    var = 0.5 * sigma**2 / (1.0 - a_slow / 2.0) + 0.5 * sigma**2 / (1.0 - a_fast / 2.0)
    assert dr_stationary_variance(sigma, a_slow, a_fast) == pytest.approx(var, rel=1e-12)
    n_eff = ar1_effective_samples(n_steps * n_envs, 1.0 - a_slow)
    tol = 5.0 * var * np.sqrt(2.0 / n_eff)
    assert abs(var - sigma**2) > tol  # the run can tell the prediction from plain sigma^2
    np.testing.assert_allclose(sum_sq / (n_steps * n_envs), var, rtol=0, atol=tol)


@given(st.floats(0.0, 50.0))
def test_dr_component_sigma_balances_the_energy(sigma):
    """Sec. 4.1: each of the two DR processes has sigma / sqrt(2), so their variances add up
    to sigma^2 (before the recursion's (1 - alpha/2) factor)."""
    s = dr_component_sigma(sigma)
    assert 2 * s**2 == pytest.approx(sigma**2)
    assert s == pytest.approx(sigma / np.sqrt(2.0))  # and the positive root


# --- drag ----------------------------------------------------------------------------------

@given(batch(st.floats(-30.0, 30.0)), st.floats(1e-3, 0.5))
@example(np.array([[3.0, 4.0, 0.0]]), 0.02)
def test_drag_along_relative_velocity_and_quadratic(v_rel, cda):
    """DESIGN 5: F = 0.5 rho CdA |v_r| v_r points along the relative air
    velocity, has magnitude 0.5 rho CdA |v_r|^2, and doubling v_r quadruples it."""
    zero = np.zeros_like(v_rel)
    force = drag_force(v_rel, zero, cda)
    speed = norm(v_rel)
    np.testing.assert_allclose(norm(force),
                               0.5 * AIR_DENSITY_KGPM3 * cda * speed**2, rtol=1e-12, atol=1e-300)
    assert np.all(np.einsum("ij,ij->i", force, v_rel) >= 0.0)
    assert np.all(norm(np.cross(force, v_rel)) <= 1e-12 * speed * norm(force))
    np.testing.assert_allclose(drag_force(2.0 * v_rel, zero, cda), 4.0 * force, rtol=1e-14,
                               atol=1e-300)  # subnormal components lose relative precision


# Whole m/s, so that adding the same velocity c to wind and body is exact in floating point.
whole_speeds = st.integers(-40, 40).map(float)


@given(batch(whole_speeds), batch(whole_speeds), batch(whole_speeds), st.floats(1e-3, 0.5))
def test_drag_depends_only_on_relative_velocity(v_wind, v_body, c, cda):
    """DESIGN 5: the force depends on v_wind - v_body only; zero when they match."""
    v_body, c = np.resize(v_body, v_wind.shape), np.resize(c, v_wind.shape)
    force = drag_force(v_wind, v_body, cda)
    np.testing.assert_array_equal(drag_force(v_wind + c, v_body + c, cda), force)
    np.testing.assert_array_equal(drag_force(v_wind - v_body, 0.0 * v_body, cda), force)
    np.testing.assert_array_equal(drag_force(v_wind, v_wind, cda), np.zeros_like(v_wind))


# --- the stateful classes ------------------------------------------------------------------

SMALL_V_MAX = replace(WIND, v_max_mps=(0.0, 0.0, 1.0, 2.0))  # so that the clamp acts often
STAGES = [2] * 10 + [3] * 10 + [1] + [3] * 9  # one calm step in the middle


@pytest.mark.parametrize("c", [SMALL_V_MAX, replace(SMALL_V_MAX, tau_mean_s=0.5, a_max_mps2=16.0)])
def test_adversarial_wind_batched_equals_loop(c):
    """Appendix A: the batched AdversarialWind equals a plain per-environment loop of the
    pure functions in Appendix A's order (target, mean wind with Alg. 1's tau_mean, Dryden,
    clamp), with the same noise drawn from a second generator of the same seed; also under
    another authority (tau_mean, a_max) than the default."""
    n_envs, sigma = 5, 7.0
    wind = AdversarialWind(n_envs, c)
    rng, rng_oracle = np.random.default_rng(3), np.random.default_rng(3)  # same noise
    actions = np.random.default_rng(4).uniform(-2.0, 2.0, (len(STAGES), n_envs, 3))  # past the clip
    mu, x = np.zeros((n_envs, 1, 3)), np.zeros((n_envs, 1, 3))  # one (1, 3) row per env
    clamped = 0
    for stage, action in zip(STAGES, actions):
        v = wind.step(action, sigma, stage, rng)
        expected = np.zeros((n_envs, 3))
        if stage <= 1:
            mu[:], x[:] = 0.0, 0.0
        else:
            v_max, noise = c.v_max(stage), rng_oracle.standard_normal((n_envs, 3))
            for i in range(n_envs):
                target = target_wind(action[i:i + 1], v_max)
                mu[i] = mean_wind_step(mu[i], target, c.dt_s, c.tau_mean_s, c.a_max_mps2)
                x[i] = dryden_step(x[i], noise[i:i + 1], sigma, c.alpha_dryden)
                expected[i] = clamp_magnitude(mu[i] + x[i], v_max)[0]
                clamped += norm(mu[i] + x[i])[0] > v_max
        np.testing.assert_array_equal(v, expected)
        np.testing.assert_array_equal(wind.mean_wind, mu[:, 0])
        np.testing.assert_array_equal(wind.x_turb, x[:, 0])
    assert clamped > 0  # the comparison covered the clamp


def test_stochastic_wind_batched_equals_loop():
    """Sec. 4.1: the batched StochasticWind equals a per-environment loop of two Dryden
    processes (slow noise drawn first, then fast) summed and clamped."""
    n_envs, sigma, c = 5, 7.0, SMALL_V_MAX
    wind = StochasticWind(n_envs, c)
    rng, rng_oracle = np.random.default_rng(3), np.random.default_rng(3)  # same noise
    slow, fast = np.zeros((n_envs, 1, 3)), np.zeros((n_envs, 1, 3))
    s, clamped = sigma / np.sqrt(2.0), 0
    for stage in STAGES:
        v = wind.step(sigma, stage, rng)
        expected = np.zeros((n_envs, 3))
        if stage <= 1:
            slow[:], fast[:] = 0.0, 0.0
        else:
            v_max = c.v_max(stage)
            noise_slow, noise_fast = rng_oracle.standard_normal((2, n_envs, 3))
            for i in range(n_envs):
                slow[i] = dryden_step(slow[i], noise_slow[i:i + 1], s, c.alpha_slow)
                fast[i] = dryden_step(fast[i], noise_fast[i:i + 1], s, c.alpha_fast)
                expected[i] = clamp_magnitude(slow[i] + fast[i], v_max)[0]
                clamped += norm(slow[i] + fast[i])[0] > v_max
        np.testing.assert_array_equal(v, expected)
        np.testing.assert_array_equal(wind.mean_wind, slow[:, 0])
        np.testing.assert_array_equal(wind.x_fast, fast[:, 0])
    assert clamped > 0


STATE = {AdversarialWind: ("mu", "x_turb"), StochasticWind: ("x_slow", "x_fast")}


def advance(wind, rng, stage=3, steps=5):
    """Step either wind class a few times with sigma = 7 and random actions."""
    for _ in range(steps):
        if isinstance(wind, AdversarialWind):
            wind.step(rng.uniform(-1.0, 1.0, (wind.num_envs, 3)), 7.0, stage, rng)
        else:
            wind.step(7.0, stage, rng)


@pytest.mark.parametrize("cls", [AdversarialWind, StochasticWind])
@pytest.mark.parametrize("calm_stage", [0, 1])
def test_calm_stages_give_zero_wind_and_reset(cls, calm_stage):
    """Appendix A: "if S <= 1": the wind state is zeroed and the wind is exactly 0, and no
    noise is drawn (the algorithm returns before step 2)."""
    wind, rng = cls(4), np.random.default_rng(0)
    advance(wind, rng)
    assert all(np.any(getattr(wind, name) != 0.0) for name in STATE[cls])
    state_before = rng.bit_generator.state
    args = (np.ones((4, 3)), 7.0) if cls is AdversarialWind else (7.0,)
    np.testing.assert_array_equal(wind.step(*args, calm_stage, rng), np.zeros((4, 3)))
    for name in STATE[cls]:
        np.testing.assert_array_equal(getattr(wind, name), np.zeros((4, 3)))
    assert rng.bit_generator.state == state_before


@pytest.mark.parametrize("cls", [AdversarialWind, StochasticWind])
@pytest.mark.parametrize("env_ids", [np.array([1, 4]), np.array([0, 1, 0, 0, 1, 0], dtype=bool)])
def test_reset_zeroes_only_selected_envs(cls, env_ids):
    """Episode resets: only the selected environments lose their wind state."""
    wind, rng = cls(6), np.random.default_rng(1)
    advance(wind, rng)
    before = {name: getattr(wind, name).copy() for name in STATE[cls]}
    wind.reset(env_ids)
    selected = np.zeros(6, dtype=bool)
    selected[env_ids] = True
    for name in STATE[cls]:
        np.testing.assert_array_equal(getattr(wind, name)[selected], 0.0)
        np.testing.assert_array_equal(getattr(wind, name)[~selected], before[name][~selected])
        assert np.all(before[name][~selected] != 0.0)


@pytest.mark.parametrize("action", [np.zeros((3, 3)), np.zeros((4, 2)), np.full((4, 3), np.nan)])
def test_adversarial_wind_rejects_bad_action(action):
    """Sec. 3.1: the wind agent's action is one 3-D vector per environment."""
    with pytest.raises(ValueError, match=r"shape \(4, 3\)"):
        AdversarialWind(4).step(action, 7.0, 2, np.random.default_rng(0))


def test_the_default_authority_is_the_texts_tau_and_appendix_as_a_max():
    """Alg. 1's tau_mean defaults to Sec. 3.2's tau = L / V (4 s) and a_max to 4 m/s^2 (DESIGN 5)."""
    assert WIND.tau_mean_s == WIND.tau_s == 4.0 and WIND.a_max_mps2 == 4.0
    with pytest.raises(ValueError, match="tau_mean_s"):
        replace(WIND, tau_mean_s=0.0)


@given(st.sampled_from([(4.0, 4.0), (1.0, 4.0), (0.5, 16.0), (0.5, 4.0)]), st.integers(1, 150))
def test_a_held_target_is_followed_at_the_authoritys_pace(authority, steps):
    """Appendix A, step 1 under authority (tau_mean, a_max): from mu = 0 towards a held target
    the mean wind is the filter's target (1 - a_c^k) while its change stays under a_max dt, and
    never changes faster than a_max dt a step (turbulence off: sigma 0)."""
    tau, a_max = authority
    c = replace(WIND, tau_mean_s=tau, a_max_mps2=a_max)
    wind, rng = AdversarialWind(1, c), np.random.default_rng(0)
    target = c.v_max(3) * np.tanh(1.0)
    a_c, mu, free = np.exp(-c.dt_s / tau), 0.0, True
    for _ in range(steps):
        before = wind.mean_wind[0, 0]
        wind.step(np.array([[1.0, 0.0, 0.0]]), 0.0, 3, rng)
        step = wind.mean_wind[0, 0] - before
        assert step <= a_max * c.dt_s + 1e-12
        free &= (1 - a_c) * (target - before) <= a_max * c.dt_s
        mu = a_c * mu + (1 - a_c) * target
    if free:  # the change limit never bound: the plain filter
        assert wind.mean_wind[0, 0] == pytest.approx(target * (1 - a_c**steps), rel=1e-9)


def test_the_dr_and_evaluation_winds_ignore_the_adversarial_winds_authority():
    """tau_mean and a_max belong to the adversarial mean wind alone: the DR wind (training and
    evaluation) draws and blows the same numbers under any authority."""
    fast = replace(WIND, tau_mean_s=0.5, a_max_mps2=16.0)
    out = []
    for c in (WIND, fast):
        wind, rng = StochasticWind(4, c), np.random.default_rng(7)
        out.append(np.array([wind.step(16.0, 3, rng) for _ in range(300)]))
    np.testing.assert_array_equal(out[0], out[1])
