"""Appendix D, Table 4: every reward term, its active condition and weight (rewards.py)."""

import dataclasses

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

import rewards as rw

DIST = st.floats(0.0, 5.0)
VEC = st.lists(st.floats(-5.0, 5.0), min_size=3, max_size=3).map(np.array)


def unit(v):
    n = np.linalg.norm(v)
    return v / n if n > 1e-6 else np.array([0.0, 0.0, 1.0])


def test_weights_are_appendix_d():
    """Table 4 of the paper, term by term (crash_penalty is the kit's addition)."""
    paper = {"distance_to_goal": 30.0, "proximity_bonus": 25.0, "smooth_landing": 18.0, "time_shaping": 0.5,
             "alignment_reward": 2.5, "magnet_reward": 1000.0, "orientation": 2.5, "arm_go_safe": 0.1,
             "arm_hold_still": 0.08, "arm_near_jitter": 0.025, "zero_sum": 1.0, "wind_distance": 3.0,
             "wind_instability": 2.0, "wind_misalignment": 2.0, "wind_crash_bonus": 25.0, "wind_attrition": 8.0,
             "wind_force_penalty": 0.1}
    weights = dataclasses.asdict(rw.RewardWeights())
    assert rw.REWARD_WEIGHTS == rw.RewardWeights()
    assert {k: v for k, v in weights.items() if k != "crash_penalty"} == paper
    assert set(rw.TEAM_A_TERMS) == set(paper) - set(rw.TEAM_B_TERMS) | {"crash_penalty"}
    assert rw.TEAM_B_TERMS[0] == "zero_sum"


@given(DIST, DIST)
def test_distance_to_goal_is_one_at_the_goal_and_falls_with_distance(d1, d2):
    """distance_to_goal = 1 - tanh(d / 0.8): 1 at d = 0, in (0, 1], decreasing; the wind's
    wind_distance is its complement."""
    a, b = rw.distance_to_goal(np.array([d1, d2]))
    assert 0.0 < a <= 1.0 and 0.0 < b <= 1.0
    if d1 < d2:
        assert a >= b
    assert rw.distance_to_goal(np.array([0.0]))[0] == 1.0
    np.testing.assert_allclose(rw.wind_distance(np.array([d1])), 1.0 - rw.distance_to_goal(np.array([d1])),
                               atol=1e-15)


@given(DIST, VEC)
@example(0.25, np.zeros(3))  # on the radius: not inside
@example(0.1, np.array([3.0, 1.0, 0.0]))  # sum v^2 = 10 exactly: not slow
def test_proximity_and_smooth_landing_conditions(d, v):
    """Appendix D: proximity_bonus when d < 0.25 m; smooth_landing when also sum v_b^2 < 10."""
    near = d < 0.25
    assert rw.proximity_bonus(np.array([d]))[0] == float(near)
    assert rw.smooth_landing(np.array([d]), v[None])[0] == float(near and np.sum(v**2) < 10.0)


@given(st.integers(0, 250))
def test_time_shaping_decays_linearly_over_the_episode(step):
    assert rw.time_shaping(step, 250) == pytest.approx(1.0 - step / 250)
    assert rw.time_shaping(0, 250) == 1.0 and rw.time_shaping(250, 250) == 0.0


@given(DIST, VEC, VEC)
@example(0.9, np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.0]))  # on the radius: off
def test_alignment_reward_only_when_near(d, up, axis):
    """alignment_reward = z_drone . z_ee while d < 0.9 m, else 0; within [-1, 1]."""
    up, axis = unit(up), unit(axis)
    got = rw.alignment_reward(np.array([d]), up[None], axis[None])[0]
    assert -1.0 - 1e-12 <= got <= 1.0 + 1e-12
    assert got == (pytest.approx(float(up @ axis)) if d < 0.9 else 0.0)
    np.testing.assert_allclose(rw.wind_misalignment(up[None], axis[None]), [1.0 - up @ axis], atol=1e-15)


@given(VEC)
def test_orientation_and_instability_are_the_up_components(v):
    """orientation (arm) = z_ee . up; wind_instability = 1 - z_drone . up, 0 when level."""
    z = unit(v)
    assert rw.orientation(z[None])[0] == z[2]
    assert 0.0 <= rw.wind_instability(z[None])[0] <= 2.0
    assert rw.wind_instability(z[None])[0] == pytest.approx(1.0 - z[2])


@given(DIST, st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6).map(np.array),
       st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6).map(np.array))
@example(1.0, np.array([0.3, 0, 0, 0, 0, 0]), np.ones(6))  # |q - q0| = 0.3 exactly: unsafe
@example(0.9, np.zeros(6), np.ones(6))  # d = 0.9 exactly: far
def test_arm_terms_split_far_near_and_safe_unsafe(d, dev, qd):
    """Appendix D: far + unsafe -> arm_go_safe = -|q - q0|; far + safe -> arm_hold_still =
    -|qdot|^2; near -> arm_near_jitter = -|a - a_prev|^2; each is 0 outside its condition
    and never positive."""
    far, safe = d >= 0.9, np.linalg.norm(dev) < 0.3
    D = np.array([d])
    go = rw.arm_go_safe(D, dev[None])[0]
    hold = rw.arm_hold_still(D, dev[None], qd[None])[0]
    jitter = rw.arm_near_jitter(D, qd[None] / 3, dev[None])[0]
    assert max(go, hold, jitter) <= 0.0
    assert go == (pytest.approx(-np.linalg.norm(dev)) if far and not safe else 0.0)
    assert hold == (pytest.approx(-np.sum(qd**2)) if far and safe else 0.0)
    assert jitter == (pytest.approx(-np.sum((qd / 3 - dev) ** 2)) if not far else 0.0)


@given(VEC)
def test_wind_force_penalty_is_minus_the_squared_force(f):
    assert rw.wind_force_penalty(f[None])[0] == pytest.approx(-np.sum(f**2))


def random_state(rng, n=32):
    up = rng.normal(size=(n, 3))
    axis = rng.normal(size=(n, 3))
    outcome = rng.integers(0, 4, n)  # 0 none, 1 success, 2 crash, 3 timeout
    return {"dist_m": rng.uniform(0, 2, n), "drone_vel": rng.normal(0, 2, (n, 3)),
            "drone_up": up / np.linalg.norm(up, axis=1, keepdims=True),
            "ee_axis": axis / np.linalg.norm(axis, axis=1, keepdims=True),
            "joint_dev": rng.normal(0, 0.3, (n, 6)), "joint_vel": rng.normal(0, 1, (n, 6)),
            "arm_action": rng.uniform(-1, 1, (n, 6)), "prev_arm_action": rng.uniform(-1, 1, (n, 6)),
            "wind_force": rng.normal(0, 3, (n, 3)), "step": rng.integers(1, 251, n), "episode_steps": 250,
            "success": outcome == 1, "crash": outcome == 2, "timeout": outcome == 3}


@given(st.integers(0, 2**32 - 1))
def test_team_rewards_sums_and_zero_sum(seed):
    """r_A is the sum of Team A's weighted terms, r_B = -r_A + the wind's shaping terms
    (Sec. 3.3: zero-sum plus shaping); per-step terms scale with dt, one-off terms
    (magnet at success, crash penalty and bonus, attrition at timeout) do not."""
    s = random_state(np.random.default_rng(seed))
    r_a, r_b, terms = rw.team_rewards(s, 0.02)
    np.testing.assert_allclose(r_a, sum(terms[k] for k in rw.TEAM_A_TERMS))
    np.testing.assert_allclose(terms["zero_sum"], -r_a)
    np.testing.assert_allclose(r_b, -r_a + sum(terms[k] for k in rw.TEAM_B_TERMS[1:]))
    once = {"magnet_reward": "success", "crash_penalty": "crash", "wind_crash_bonus": "crash",
            "wind_attrition": "timeout"}
    _, _, doubled = rw.team_rewards(s, 0.04)
    for k in rw.TEAM_A_TERMS + rw.TEAM_B_TERMS[1:]:
        if k in once:
            np.testing.assert_array_equal(doubled[k], terms[k])
            assert np.all(terms[k][~s[once[k]]] == 0.0) and np.all(terms[k][s[once[k]]] != 0.0)
        else:
            np.testing.assert_allclose(doubled[k], 2 * terms[k], atol=1e-12)
    assert np.all(terms["crash_penalty"] <= 0.0) and np.all(terms["magnet_reward"] >= 0.0)


def test_one_off_terms_and_the_winds_crash_pay():
    """Each outcome moves the team rewards by its one-off weights alone: a success pays Team A
    magnet_reward (and the wind -magnet_reward through zero_sum); a crash costs Team A
    crash_penalty and pays the wind wind_crash_pay = wind_crash_bonus + crash_penalty = 50; a
    time-out pays the wind wind_attrition."""
    w = rw.REWARD_WEIGHTS
    base = random_state(np.random.default_rng(0), n=1)
    none = {**base, "success": np.array([False]), "crash": np.array([False]), "timeout": np.array([False])}
    r_a0, r_b0, _ = rw.team_rewards(none, 0.02)
    moved = {}
    for outcome in ("success", "crash", "timeout"):
        r_a, r_b, _ = rw.team_rewards({**none, outcome: np.array([True])}, 0.02)
        moved[outcome] = (float(r_a[0] - r_a0[0]), float(r_b[0] - r_b0[0]))
    assert moved["success"] == pytest.approx((w.magnet_reward, -w.zero_sum * w.magnet_reward))
    assert moved["crash"] == pytest.approx((-w.crash_penalty, rw.wind_crash_pay()))
    assert rw.wind_crash_pay() == w.wind_crash_bonus + w.crash_penalty == 50.0
    assert moved["timeout"] == pytest.approx((0.0, w.wind_attrition))
