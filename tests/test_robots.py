"""robots.py against PyBullet: the UR10's DH forward kinematics and Jacobian, the committed URDFs
as the tables write them, and the quaternion conversions the env uses (Appendix D)."""

import numpy as np
import pybullet as p

import control
import robots

def test_fk_matches_pybullet_on_random_angles():
    """NumPy DH forward kinematics equals PyBullet's flange pose to < 1 mm (and 1e-6 in R)."""
    c = p.connect(p.DIRECT)
    try:
        arm = p.loadURDF(robots.UR10_URDF, useFixedBase=True, physicsClientId=c)
        rng = np.random.default_rng(0)
        qs = rng.uniform(-2 * np.pi, 2 * np.pi, (200, 6))
        pos, R = robots.ur10_fk(qs)
        for q, pos_k, R_k in zip(qs, pos, R):
            for j in range(6):
                p.resetJointState(arm, j, q[j], physicsClientId=c)
            s = p.getLinkState(arm, 6, computeForwardKinematics=1, physicsClientId=c)
            assert np.abs(np.array(s[4]) - pos_k).max() < 1e-3
            R_pb = np.array(p.getMatrixFromQuaternion(s[5])).reshape(3, 3)
            assert np.abs(R_pb - R_k).max() < 1e-6
    finally:
        p.disconnect(c)


def test_jacobian_matches_finite_difference():
    rng = np.random.default_rng(1)
    q = rng.uniform(-np.pi, np.pi, (5, 6))
    qd = rng.standard_normal((5, 6))
    h = 1e-6
    v_fd = (robots.ur10_fk(q + h * qd)[0] - robots.ur10_fk(q - h * qd)[0]) / (2 * h)
    v = np.einsum("nij,nj->ni", robots.ur10_jacobian(robots.ur10_frames(q))[:, :3], qd)
    np.testing.assert_allclose(v, v_fd, atol=1e-6)


def test_committed_urdfs_are_the_tables():
    """assets/*.urdf are exactly what robots.py writes from its tables (one source of numbers)."""
    with open(robots.UR10_URDF) as f:
        assert f.read() == robots.ur10_urdf()
    with open(robots.QUADROTOR_URDF) as f:
        assert f.read() == robots.quadrotor_urdf()


def test_quaternion_round_trip():
    rng = np.random.default_rng(2)
    q = rng.standard_normal((50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q *= np.sign(q[:, 3:4])
    np.testing.assert_allclose(control.matrix_to_quat(control.quat_to_matrix(q)), q, atol=1e-9)
    R_pb = np.array([p.getMatrixFromQuaternion(x) for x in q]).reshape(-1, 3, 3)
    np.testing.assert_allclose(control.quat_to_matrix(q), R_pb, atol=1e-9)
