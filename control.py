"""The drone's and the arm's low-level control and the frame maths they need.

The paper gives neither controller (Sec. 3.1 names only the actions: collective thrust and
three body rates for the drone, six joint position targets for the arm), so each function
here is an ``Implementation detail``; all are pure, batched over N envs, NumPy in and out.

Rate controller: thrust T = m g (1 + a_0), so a zero action hovers; body-rate targets
w* = max_rate * a_1..3; body torque tau = I k (w* - w) + w x I w with k =
``Quadrotor.rate_gain_per_s``. Arm servo: a first-order lag towards the joint targets
(``ARM_SERVO_TAU_S``), limited to the UR10's joint speeds.

| symbol            | code name              | units |
|-------------------|------------------------|-------|
| q (quaternion)    | ``quat``               | x y z w (PyBullet's order) |
| R                 | ``R``, (N, 3, 3)       | body -> env frame |
| T                 | ``thrust_from_action`` | N     |
| tau               | ``rate_controller``    | N m (world frame) |
| q_arm, q*         | ``q``, ``q_target``    | rad   |
| tau_servo         | ``ARM_SERVO_TAU_S``    | s     |
"""

import numpy as np

import robots
from constants import CONTROL_DT_S, GRAVITY_MPS2
from robots import QUADROTOR, cross

ARM_SERVO_TAU_S = 0.1  # Implementation detail: time constant of the arm's joint servo


def _quadratic_form_of_rotation():
    """M (16, 9) with R.flat = (q outer q).flat @ M for a unit quaternion q = (x, y, z, w)."""
    x, y, z, w = range(4)
    entries = [  # R_ij as sum of coefficient * q_a * q_b (homogeneous: valid for |q| = 1)
        [(1, x, x), (-1, y, y), (-1, z, z), (1, w, w)], [(2, x, y), (-2, z, w)], [(2, x, z), (2, y, w)],
        [(2, x, y), (2, z, w)], [(-1, x, x), (1, y, y), (-1, z, z), (1, w, w)], [(2, y, z), (-2, x, w)],
        [(2, x, z), (-2, y, w)], [(2, y, z), (2, x, w)], [(-1, x, x), (-1, y, y), (1, z, z), (1, w, w)],
    ]
    M = np.zeros((4, 4, 9))
    for k, terms in enumerate(entries):
        for coef, a, b in terms:
            M[a, b, k] += coef
    return M.reshape(16, 9)


_QUAT_TO_MATRIX = _quadratic_form_of_rotation()


def quat_to_matrix(q):
    """Rotation matrices (N, 3, 3) of unit quaternions (N, 4) in PyBullet's x y z w order."""
    qq = (q[:, :, None] * q[:, None, :]).reshape(-1, 16)
    return (qq @ _QUAT_TO_MATRIX).reshape(-1, 3, 3)


def matrix_to_quat(R):
    """Unit quaternions (N, 4), x y z w with w >= 0, of rotation matrices (N, 3, 3)."""
    w = np.sqrt(np.maximum(0.0, 1 + R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2])) / 2
    x = np.sqrt(np.maximum(0.0, 1 + R[:, 0, 0] - R[:, 1, 1] - R[:, 2, 2])) / 2
    y = np.sqrt(np.maximum(0.0, 1 - R[:, 0, 0] + R[:, 1, 1] - R[:, 2, 2])) / 2
    z = np.sqrt(np.maximum(0.0, 1 - R[:, 0, 0] - R[:, 1, 1] + R[:, 2, 2])) / 2
    x = np.copysign(x, R[:, 2, 1] - R[:, 1, 2])  # R_21 - R_12 = 4 w x, and so on
    y = np.copysign(y, R[:, 0, 2] - R[:, 2, 0])
    z = np.copysign(z, R[:, 1, 0] - R[:, 0, 1])
    q = np.stack([x, y, z, w], axis=1)
    half = w < HALF_TURN_W  # 4 w x ... vanish: the signs come from R's symmetric part instead
    if half.any():
        q[half] = _half_turn_quat(R[half], np.abs(q[half, :3]), w[half])
    return q


HALF_TURN_W = 1e-6  # below this w, the signs of 4 w x, 4 w y, 4 w z are rounding noise


def _half_turn_quat(R, xyz, w):
    """Quaternions of rotations near a half turn (w ~ 0), (M, 4), w >= 0: the largest of |x|,
    |y|, |z| (index k) taken positive, the other two signed by R_kj + R_jk = 4 q_k q_j, and w by
    the antisymmetric part 4 w q_k; then the whole quaternion flipped where w < 0."""
    sym = R + R.transpose(0, 2, 1)  # (M, 3, 3): 4 q_i q_j off the diagonal
    k = np.argmax(xyz, axis=1)
    rows = np.arange(len(R))
    signs = np.where(sym[rows, k] < 0, -1.0, 1.0)  # (M, 3): sign of q_k q_j, j = 0, 1, 2
    signs[rows, k] = 1.0
    anti = np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], axis=1)
    q = np.concatenate([xyz * signs, np.where(anti[rows, k] < 0, -w, w)[:, None]], axis=1)
    return np.where(q[:, 3:] < 0, -q, q)


def deck_rotation(roll, pitch):
    """Deck attitude R = Ry(pitch) Rx(roll), (N, 3, 3), from the sea's roll and pitch (rad)."""
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    R = np.zeros(roll.shape + (3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = cp, sp * sr, sp * cr
    R[:, 1, 1], R[:, 1, 2] = cr, -sr
    R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = -sp, cp * sr, cp * cr
    return R


def matvec(M, v):
    """Batched matrix-vector product (N, i, j) x (N, j) -> (N, i)."""
    return (M @ v[..., None])[..., 0]


def rate_controller(R, ang_vel_world, rate_target_body, quad=QUADROTOR):
    """Implementation detail: body-rate P controller with gyroscopic feed-forward -> world torque."""
    inertia = quad.inertia_kgm2
    w_body = matvec(R.transpose(0, 2, 1), ang_vel_world)  # R^T w
    tau_body = inertia * quad.rate_gain_per_s * (rate_target_body - w_body)
    tau_body += cross(w_body, inertia * w_body)
    return matvec(R, tau_body)


def arm_servo_step(q, q_target, dt=CONTROL_DT_S, tau=ARM_SERVO_TAU_S,
                   qd_max=np.asarray(robots.UR10_MAX_SPEED_RADPS)):
    """Implementation detail: joint servo q' = q + (1 - e^(-dt/tau))(q* - q), speed-limited.

    Returns the new joint positions and the joint velocities over the step, each (N, 6).
    """
    dq = np.clip((1.0 - np.exp(-dt / tau)) * (q_target - q), -qd_max * dt, qd_max * dt)
    return q + dq, dq / dt


def thrust_from_action(a_thrust, quad=QUADROTOR):
    """Implementation detail: collective thrust T = m g (1 + a) in [0, T_max]; a = 0 hovers."""
    return np.clip(quad.mass_kg * GRAVITY_MPS2 * (1.0 + a_thrust), 0.0, quad.max_thrust_n)
