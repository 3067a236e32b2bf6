"""Property tests of control.py's frame maths and low-level control and of the outcome rules in task.py."""

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import control
import robots
from constants import CONTROL_DT_S, EPISODE_STEPS, GRAVITY_MPS2
from robots import QUADROTOR
from task import (
    CAPTURE_HOLD_STEPS,
    CAPTURE_RADIUS_M,
    CAPTURE_SPEED_MPS,
    CRASH_CAUSES,
    crash_cause,
    episode_outcome,
)

EYE = np.eye(3)
EPS = np.finfo(float).eps


# --- independent oracles -------------------------------------------------------------------

def hamilton(a, b):
    """Hamilton product of quaternions (..., 4) in x y z w order."""
    av, aw, bv, bw = a[..., :3], a[..., 3:], b[..., :3], b[..., 3:]
    vec = aw * bv + bw * av + np.cross(av, bv)
    return np.concatenate([vec, aw * bw - np.sum(av * bv, axis=-1, keepdims=True)], axis=-1)


def rotate_by_sandwich(q, v):
    """Vector part of q (v, 0) q*, the rotation of v by the unit quaternion q."""
    conj = q * np.array([-1.0, -1.0, -1.0, 1.0])
    pure = np.concatenate([v, np.zeros(v.shape[:-1] + (1,))], axis=-1)
    return hamilton(hamilton(q, pure), conj)[..., :3]


def rot_x(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def same_up_to_sign(p, q, atol):
    """Row-wise: p = q or p = -q within atol."""
    return np.minimum(np.abs(p - q).max(axis=1), np.abs(p + q).max(axis=1)) <= atol


# --- strategies ----------------------------------------------------------------------------

def raw_quats(max_n=8):
    return arrays(float, st.tuples(st.integers(1, max_n), st.just(4)), elements=st.floats(-1.0, 1.0))


def normalised(q):
    """Rows scaled to unit norm; rows too short to carry a direction become the identity."""
    n = np.linalg.norm(q, axis=1, keepdims=True)
    return np.where(n > 1e-3, q / np.maximum(n, 1e-3), np.array([0.0, 0.0, 0.0, 1.0]))


def off_half_turn(q):
    """Unit quaternions with |w| >= 1e-6 (rotations by less than pi - 2e-6 rad)."""
    q = normalised(q)
    q[:, 3] = np.where(np.abs(q[:, 3]) < 2e-6, np.copysign(2e-6, q[:, 3]), q[:, 3])
    return q / np.linalg.norm(q, axis=1, keepdims=True)


unit_quats = raw_quats().map(normalised)
rates = st.floats(-20.0, 20.0)  # rad/s, beyond the 3/3/1.5 rad/s targets of the actions


def vec3s(n, elements=rates):
    return arrays(float, (n, 3), elements=elements)


@st.composite
def rotations_and_rates(draw, n_vectors):
    """(R (N, 3, 3) from unit quaternions, n_vectors rate arrays (N, 3))."""
    R = control.quat_to_matrix(draw(unit_quats))
    return (R,) + tuple(draw(vec3s(len(R))) for _ in range(n_vectors))


# --- quaternions and rotation matrices ----------------------------------------------------

@given(unit_quats)
@example(np.array([[0.0, 0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 0.0], [0.5, -0.5, 0.5, -0.5]]))
def test_quat_to_matrix_is_a_rotation_even_in_q(q):
    """Implementation detail (control.py): quat_to_matrix of a unit quaternion is orthonormal
    with det +1, and q and -q give the same matrix."""
    R = control.quat_to_matrix(q)
    assert R.shape == (len(q), 3, 3)
    np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.broadcast_to(EYE, R.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-14)
    np.testing.assert_array_equal(control.quat_to_matrix(-q), R)


@given(unit_quats.flatmap(lambda q: st.tuples(st.just(q), vec3s(len(q), st.floats(-10.0, 10.0)))))
@example((np.array([[0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)]]), np.array([[1.0, 0.0, 0.0]])))  # +90 deg about z
def test_quat_to_matrix_rotates_like_the_sandwich_product(q_and_v):
    """Implementation detail (control.py): R v equals the vector part of q (v, 0) q* (Hamilton
    product, x y z w order): R is body -> env for PyBullet's quaternion."""
    q, v = q_and_v
    np.testing.assert_allclose(control.matvec(control.quat_to_matrix(q), v), rotate_by_sandwich(q, v),
                               atol=1e-13)


@given(unit_quats)
def test_quat_to_matrix_batched_equals_row_by_row(q):
    """Implementation detail (control.py): quat_to_matrix is batched over N: row i of the batch
    is the matrix of q[i] alone."""
    R = control.quat_to_matrix(q)
    for i in range(len(q)):  # len(q) >= 1 by the strategy
        np.testing.assert_allclose(R[i], control.quat_to_matrix(q[i:i + 1])[0], rtol=0, atol=1e-15)


@given(raw_quats().map(off_half_turn))
@example(normalised(np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, -1.0], [0.6, -0.48, 0.64, 2e-6]])))
def test_matrix_to_quat_inverts_quat_to_matrix_up_to_sign(q):
    """Implementation detail (control.py): matrix_to_quat(quat_to_matrix(q)) is +-q with w >= 0,
    for rotations away from a half turn (|w| >= 1e-6; half turns and near ones: the next two tests).

    atol 1e-7: each component comes out of a square root, so a component near 0 carries an
    error of sqrt(eps) ~ 1.5e-8."""
    p = control.matrix_to_quat(control.quat_to_matrix(q))
    assert (p[:, 3] >= 0).all()
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), 1.0, atol=1e-7)
    np.testing.assert_allclose(p, q * np.sign(q[:, 3:4]), atol=1e-7)


@given(arrays(float, (1, 3), elements=st.floats(-1.0, 1.0)))
@example(np.array([[0.6, -0.48, 0.64]]))  # a half turn about an axis with mixed signs
def test_matrix_to_quat_inverts_quat_to_matrix_at_half_turns(axis):
    """Implementation detail (control.py): matrix_to_quat(quat_to_matrix(q)) is +-q also for a
    half turn, q = (axis, 0); compared through the rotation it gives back."""
    n = np.linalg.norm(axis)
    q = np.concatenate([axis / n, [[0.0]]], axis=1) if n > 1e-3 else np.array([[1.0, 0.0, 0.0, 0.0]])
    R = control.quat_to_matrix(q)
    np.testing.assert_allclose(control.quat_to_matrix(control.matrix_to_quat(R)), R, atol=1e-7)


@given(arrays(float, (1, 3), elements=st.floats(-1.0, 1.0)), st.floats(1e-7, 9e-7))
@example(np.array([[0.6, 0.48, -0.64]]), 3e-7)  # largest component negative
def test_matrix_to_quat_inverts_quat_to_matrix_near_half_turns(axis, w):
    """Implementation detail (control.py): matrix_to_quat(quat_to_matrix(q)) is +-q also just
    short of a half turn, 0 < w < 1e-6; compared through the rotation it gives back."""
    n = np.linalg.norm(axis)
    axis = axis / n if n > 1e-3 else np.array([[1.0, 0.0, 0.0]])
    q = np.concatenate([axis * np.sqrt(1.0 - w * w), [[w]]], axis=1)
    R = control.quat_to_matrix(q)
    np.testing.assert_allclose(control.quat_to_matrix(control.matrix_to_quat(R)), R, atol=1e-7)


angles = st.floats(-np.pi, np.pi)


@given(st.integers(1, 8).flatmap(lambda n: st.tuples(arrays(float, n, elements=angles),
                                                     arrays(float, n, elements=angles))))
@example((np.array([0.3, 0.0]), np.array([0.0, 0.3])))  # pure roll, pure pitch
def test_deck_rotation_is_ry_pitch_times_rx_roll(roll_pitch):
    """Implementation detail (control.py): deck_rotation(roll, pitch) = Ry(pitch) Rx(roll), a
    rotation (orthonormal, det +1), built here from the elementary matrices."""
    roll, pitch = roll_pitch
    R = control.deck_rotation(roll, pitch)
    assert R.shape == (len(roll), 3, 3)
    for i in range(len(roll)):  # len >= 1 by the strategy
        np.testing.assert_allclose(R[i], rot_y(pitch[i]) @ rot_x(roll[i]), atol=1e-15)
    np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.broadcast_to(EYE, R.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-14)


def test_deck_rotation_of_a_level_deck_is_the_identity():
    """Implementation detail (control.py): zero roll and pitch give exactly the identity."""
    np.testing.assert_array_equal(control.deck_rotation(np.zeros(3), np.zeros(3)), np.tile(EYE, (3, 1, 1)))


# --- rate controller -----------------------------------------------------------------------

K_I = QUADROTOR.rate_gain_per_s * np.asarray(QUADROTOR.inertia_kgm2)  # I k, diagonal


@given(rotations_and_rates(3))
def test_rate_controller_is_linear_in_the_rate_target(args):
    """DESIGN 12: tau = I k (w* - w) + w x I w: at fixed attitude and rates the world torque
    changes with the target as R I k (w*_1 - w*_2)."""
    R, w_world, target_1, target_2 = args
    diff = control.rate_controller(R, w_world, target_1) - control.rate_controller(R, w_world, target_2)
    np.testing.assert_allclose(diff, np.einsum("nij,nj->ni", R, K_I * (target_1 - target_2)), atol=1e-11)


@given(rotations_and_rates(1))
@example((np.tile(EYE, (1, 1, 1)), np.array([[0.0, 0.0, 0.0]])))
def test_rate_controller_at_the_target_leaves_the_gyroscopic_term(args):
    """DESIGN 12: with w* = w (body frame) the P term vanishes and tau = R (w x I w)."""
    R, w_body = args
    w_world = np.einsum("nij,nj->ni", R, w_body)
    gyro_body = np.cross(w_body, np.asarray(QUADROTOR.inertia_kgm2) * w_body)
    np.testing.assert_allclose(control.rate_controller(R, w_world, w_body),
                               np.einsum("nij,nj->ni", R, gyro_body), atol=1e-11)


@given(rotations_and_rates(2), unit_quats)
def test_rate_controller_is_frame_covariant(args, q_world):
    """Implementation detail (control.py): the controller works in the body frame, so turning
    the world by Q (R -> Q R, w_world -> Q w_world, same body-rate target) turns the world
    torque by Q."""
    R, w_world, target = args
    Q = control.quat_to_matrix(np.resize(q_world, (len(R), 4)))
    tau = control.rate_controller(R, w_world, target)
    turned = control.rate_controller(Q @ R, np.einsum("nij,nj->ni", Q, w_world), target)
    np.testing.assert_allclose(turned, np.einsum("nij,nj->ni", Q, tau), atol=1e-11)


# --- thrust --------------------------------------------------------------------------------

WEIGHT_N = QUADROTOR.mass_kg * GRAVITY_MPS2


@given(arrays(float, st.integers(1, 16), elements=st.floats(-5.0, 5.0)))
@example(np.array([-1.0, 0.0, 1.0, np.nextafter(-1.0, 0.0), np.nextafter(1.0, 0.0)]))
def test_thrust_is_m_g_one_plus_a_within_zero_and_max(a):
    """DESIGN 3 and 12: T = m g (1 + a_0), clipped to [0, 2 m g]; monotone in a; a = 0 hovers."""
    t = control.thrust_from_action(a)
    assert ((t >= 0.0) & (t <= QUADROTOR.max_thrust_n)).all()
    assert QUADROTOR.max_thrust_n == pytest.approx(2.0 * WEIGHT_N)
    order = np.argsort(a, kind="stable")
    assert (np.diff(t[order]) >= 0).all()
    linear = WEIGHT_N + WEIGHT_N * a  # m g (1 + a), grouped otherwise than the code
    inside = (linear >= 0.0) & (linear <= QUADROTOR.max_thrust_n)
    np.testing.assert_allclose(t[inside], linear[inside], rtol=1e-14, atol=4 * EPS * WEIGHT_N)
    np.testing.assert_allclose(t[a <= -1.0], 0.0, atol=0)
    np.testing.assert_allclose(t[a >= 1.0], QUADROTOR.max_thrust_n, rtol=1e-15)
    np.testing.assert_allclose(control.thrust_from_action(np.zeros(1)), WEIGHT_N, rtol=1e-15)


# --- arm servo -----------------------------------------------------------------------------

LIMIT_RADPS = np.asarray(robots.UR10_MAX_SPEED_RADPS)
joint_angles = st.floats(-2 * np.pi, 2 * np.pi, allow_subnormal=False)
joint_steps = st.one_of(st.floats(-0.5, 0.5, allow_subnormal=False), st.floats(-10.0, 10.0))


@st.composite
def joints_and_targets(draw):
    """q (N, 6) and q* (N, 6), q* near q often enough that both branches (lag, limit) occur."""
    n = draw(st.integers(1, 6))
    q = draw(arrays(float, (n, 6), elements=joint_angles))
    return q, q + draw(arrays(float, (n, 6), elements=joint_steps))


@given(joints_and_targets())
@example((np.zeros((1, 6)), np.array([[0.01, -0.01, 0.3, -0.3, 10.0, -10.0]])))
def test_arm_servo_moves_towards_the_target_within_the_speed_limit(q_and_target):
    """DESIGN 3: the joint servo moves each joint towards its target (the step has the sign of
    q* - q), never past it, and by at most the UR10's joint speed x dt."""
    q, target = q_and_target
    q_new, qd = control.arm_servo_step(q, target)
    wanted = target - q
    # the step's sign, read off qd: q + step may round back to q for steps below ulp(q)
    moving = np.abs(wanted) >= 1e-300  # (a lag step of a subnormal difference underflows to 0)
    np.testing.assert_array_equal(np.sign(qd)[moving], np.sign(wanted)[moving])
    assert ((np.minimum(q, target) <= q_new) & (q_new <= np.maximum(q, target))).all()
    assert (np.abs(qd) <= LIMIT_RADPS * (1 + 4 * EPS)).all()


@given(joints_and_targets(), st.floats(1e-3, 0.1), st.floats(0.01, 1.0))
@example((np.zeros((1, 6)), np.array([[0.01, -0.01, 0.3, -0.3, 10.0, -10.0]])), CONTROL_DT_S,
         control.ARM_SERVO_TAU_S)
def test_arm_servo_is_the_pure_lag_under_the_limit_and_the_limit_above(q_and_target, dt, tau):
    """Implementation detail (control.py): q' - q* = e^(-dt/tau) (q - q*) where that step is
    within UR10_MAX_SPEED_RADPS x dt, else the step is +-limit x dt; qd = (q' - q) / dt."""
    q, target = q_and_target
    q_new, qd = control.arm_servo_step(q, target, dt=dt, tau=tau)
    limit = LIMIT_RADPS * dt
    lag_step = -np.expm1(-dt / tau) * (target - q)
    under = np.abs(lag_step) <= limit
    np.testing.assert_allclose((q_new - target)[under], (np.exp(-dt / tau) * (q - target))[under],
                               rtol=1e-12, atol=1e-14)
    over = ~under
    np.testing.assert_allclose((q_new - q)[over], (np.sign(target - q) * limit)[over], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(qd, (q_new - q) / dt, rtol=1e-12, atol=1e-14 / dt)


@given(arrays(float, st.tuples(st.integers(1, 6), st.just(6)), elements=joint_angles),
       st.floats(1e-3, 0.1), st.floats(0.01, 1.0))
def test_arm_servo_at_its_target_stays(q, dt, tau):
    """Implementation detail (control.py): with q* = q the servo does not move: q' = q, qd = 0."""
    q_new, qd = control.arm_servo_step(q, q.copy(), dt=dt, tau=tau)
    np.testing.assert_array_equal(q_new, q)
    np.testing.assert_array_equal(qd, np.zeros_like(q))


# --- episode outcome -----------------------------------------------------------------------

def near(value, lo, hi):
    """Floats in [lo, hi] with the boundary value and its lower neighbour pinned often."""
    return st.one_of(st.floats(lo, hi), st.sampled_from([value, float(np.nextafter(value, -np.inf))]))


env_steps = st.tuples(
    near(CAPTURE_RADIUS_M, 0.0, 1.0),  # dist_m
    near(CAPTURE_SPEED_MPS, 0.0, 6.0),  # speed_mps
    st.one_of(st.integers(0, 300), st.sampled_from([CAPTURE_HOLD_STEPS - 2, CAPTURE_HOLD_STEPS - 1])),
    st.one_of(st.integers(0, 400), st.sampled_from([EPISODE_STEPS - 1, EPISODE_STEPS])),
    st.integers(0, len(CRASH_CAUSES) - 1),  # cause
    st.booleans(),  # nonfinite
)
batches_of_env_steps = st.lists(env_steps, min_size=1, max_size=8)


def as_arrays(envs):
    dist, speed, hold, steps, cause, nonfinite = zip(*envs)
    return (np.array(dist, dtype=float), np.array(speed, dtype=float), np.array(hold, dtype=int),
            np.array(steps, dtype=int), np.array(cause, dtype=int), np.array(nonfinite, dtype=bool))


def outcome_oracle(dist, speed, hold, steps, cause, nonfinite):
    """DESIGN 4 for one env, in plain Python: (new hold, success, crash, timeout)."""
    inside = dist < CAPTURE_RADIUS_M and speed < CAPTURE_SPEED_MPS
    new_hold = hold + 1 if inside else 0
    if nonfinite:
        return new_hold, False, False, False
    if new_hold >= CAPTURE_HOLD_STEPS:
        return new_hold, True, False, False
    if cause > 0:
        return new_hold, False, True, False
    return new_hold, False, False, steps >= EPISODE_STEPS


HOLD_149 = CAPTURE_HOLD_STEPS - 1


@given(batches_of_env_steps)
@example([(0.2, 1.0, HOLD_149, EPISODE_STEPS, 2, False),  # success wins over crash and timeout
          (CAPTURE_RADIUS_M, 1.0, HOLD_149, 10, 0, False),  # on the sphere is outside
          (0.2, CAPTURE_SPEED_MPS, HOLD_149, 10, 0, False),  # at the speed limit is outside
          (0.2, 1.0, HOLD_149 - 1, EPISODE_STEPS, 0, False),  # 149 in a row: a timeout, not a success
          (0.2, 1.0, HOLD_149, 10, 0, True)])  # non-finite: no outcome even at 150
def test_episode_outcome_is_the_design_rule(envs):
    """DESIGN 4: inside = |d| < 0.5 m and |v| < 3 m/s; the hold counts inside steps and is 0
    outside; success at 150 in a row, else crash on a cause, else timeout at 250 steps; a
    non-finite env has none. Oracle: the rule written per env in plain Python."""
    hold, success, crash, timeout = episode_outcome(*as_arrays(envs))
    expected = [outcome_oracle(*env) for env in envs]
    np.testing.assert_array_equal(hold, [e[0] for e in expected])
    np.testing.assert_array_equal(success, [e[1] for e in expected])
    np.testing.assert_array_equal(crash, [e[2] for e in expected])
    np.testing.assert_array_equal(timeout, [e[3] for e in expected])


@given(batches_of_env_steps)
def test_episode_outcome_at_most_one_and_none_when_nonfinite(envs):
    """DESIGN 4: one outcome per episode: at most one of success, crash, timeout per env, and
    none for a non-finite env; an env that ends has success, crash or timeout."""
    dist, speed, hold, steps, cause, nonfinite = as_arrays(envs)
    _, success, crash, timeout = episode_outcome(dist, speed, hold, steps, cause, nonfinite)
    flags = np.stack([success, crash, timeout]).astype(int)
    assert (flags.sum(0) <= 1).all()
    assert not flags[:, nonfinite].any()
    ends = ~nonfinite & ((cause > 0) | (steps >= EPISODE_STEPS))  # a crash or the clock ran out
    assert (flags.sum(0)[ends] == 1).all()


@given(batches_of_env_steps)
def test_episode_outcome_batched_equals_per_env(envs):
    """DESIGN 4 (batched over N envs): each env's result is the one it gets alone in a batch of 1."""
    batched = episode_outcome(*as_arrays(envs))
    for i, env in enumerate(envs):  # at least one env by the strategy
        alone = episode_outcome(*as_arrays([env]))
        for b, a in zip(batched, alone):
            assert b[i] == a[0]


@given(st.lists(st.tuples(st.booleans(), st.integers(1, CAPTURE_HOLD_STEPS + 5)), min_size=1, max_size=5))
@example([(True, HOLD_149), (False, 1), (True, CAPTURE_HOLD_STEPS)])  # 149 is not enough; 150 is
@example([(True, HOLD_149), (True, 1)])  # two runs of one flag are one run
def test_success_at_the_first_step_completing_150_inside(runs):
    """DESIGN 4: stepping the rule over a sequence of inside/outside steps, the hold is the
    number of consecutive inside steps so far, and success comes exactly at the first step
    that completes CAPTURE_HOLD_STEPS consecutive inside steps (none if no run is that long)."""
    flags = [flag for flag, length in runs for _ in range(length)]
    first = next((k for k in range(len(flags)) if k + 1 >= CAPTURE_HOLD_STEPS
                  and all(flags[k + 1 - CAPTURE_HOLD_STEPS:k + 1])), None)
    hold, run, zero, no = np.zeros(1, dtype=int), 0, np.zeros(1, dtype=int), np.zeros(1, dtype=bool)
    outside_points = [(CAPTURE_RADIUS_M, 0.0), (0.0, CAPTURE_SPEED_MPS)]  # on either boundary
    for k, flag in enumerate(flags):
        dist, speed = (0.2, 1.0) if flag else outside_points[k % 2]
        hold, success, crash, timeout = episode_outcome(np.array([dist]), np.array([speed]), hold,
                                                        zero, zero, no)
        run = run + 1 if flag else 0
        assert hold[0] == run
        assert not (crash[0] or timeout[0])
        assert bool(success[0]) is (k == first), f"step {k}: success {success[0]}, first {first}"
        if success[0]:
            break


# --- crash cause ---------------------------------------------------------------------------

CAUSE_ORDER = ("bounds", "deck", "arm", "flip")  # DESIGN 4's order of precedence


@given(st.integers(1, 16).flatmap(lambda n: arrays(bool, (4, n))))
@example(np.ones((4, 1), dtype=bool))
@example(np.array([[False, False], [False, True], [False, True], [True, True]]))
def test_crash_cause_names_the_first_flag_in_order(flags):
    """DESIGN 4: crash_cause is 0 ("none") where no flag holds, else the CRASH_CAUSES index of
    the first of bounds, deck, arm, flip that holds."""
    cause = crash_cause(*flags)
    assert CRASH_CAUSES[0] == "none"
    np.testing.assert_array_equal(cause == 0, ~flags.any(axis=0))
    expected = [next((CRASH_CAUSES.index(name) for name, f in zip(CAUSE_ORDER, column) if f), 0)
                for column in flags.T]
    np.testing.assert_array_equal(cause, expected)
