"""The two robots of Team A as data: the UR10 arm (DH table, FK, URDF) and the quadrotor.

Sec. 3.1 of the paper names a UR10 arm on the ship and an Avular Vertex One quadcopter. The
kit owns both robot files (``assets/ur10.urdf``, ``assets/quadrotor.urdf``); they are written
by :func:`write_assets` from the tables below, and a test checks the committed files are what
these tables give, so the numbers live in one place.

| symbol            | code name                 | units  |
|-------------------|---------------------------|--------|
| d_i, a_i, alpha_i | ``UR10_DH``               | m, rad |
| q                 | ``q`` (N, 6)              | rad    |
| q_0 (upright)     | ``ARM_DEFAULT_Q``         | rad    |
| T_0^6             | :func:`ur10_fk`           | m      |
| J(q)              | :func:`ur10_jacobian`     | m, -   |
| m, I, T_max       | ``QUADROTOR``             | kg, kg m^2, N |

UR10 numbers are Universal Robots' published values (DH parameters, link masses, joint
limits and maximum joint torques of the CB3 UR10). Link shapes are primitive capsules drawn
along each DH segment; inertias are those of solid cylinders of the link's mass.
"""

import os
from dataclasses import dataclass

import numpy as np

from constants import GRAVITY_MPS2

ASSET_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "assets")
UR10_URDF = os.path.join(ASSET_DIR, "ur10.urdf")
QUADROTOR_URDF = os.path.join(ASSET_DIR, "quadrotor.urdf")

# Standard DH rows (d, a, alpha) of the UR10, Universal Robots' published table.
UR10_DH = np.array(
    [
        [0.1273, 0.0, np.pi / 2],
        [0.0, -0.612, 0.0],
        [0.0, -0.5723, 0.0],
        [0.163941, 0.0, np.pi / 2],
        [0.1157, 0.0, -np.pi / 2],
        [0.0922, 0.0, 0.0],
    ]
)
UR10_LINK_MASS_KG = (7.1, 12.7, 4.27, 2.0, 2.0, 0.365)  # UR10 published link masses
UR10_MAX_TORQUE_NM = (330.0, 330.0, 150.0, 56.0, 56.0, 56.0)  # UR10 published joint torques
UR10_MAX_SPEED_RADPS = (2.094, 2.094, 3.142, 3.142, 3.142, 3.142)  # 120, 120, 180 deg/s x4
UR10_JOINT_LIMIT_RAD = 2 * np.pi  # every UR10 joint turns +-360 deg
UR10_JOINT_NAMES = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")
UR10_LINK_RADIUS_M = 0.06  # Implementation detail: capsule radius of the primitive links

# Implementation detail: "upright" is the arm pointing straight up with the tool flange facing
# the sky (wrist 2 at +90 deg), so that "a point just above the end effector" lies along the
# tool axis. UR's own zero-shoulder "upright" pose has the flange facing sideways.
ARM_DEFAULT_Q = np.array([0.0, -np.pi / 2, 0.0, 0.0, np.pi / 2, 0.0])

# Implementation detail: the deck is the arm's root link (a box whose top face is the base
# frame), so that one pose reset moves deck and arm together as the ship moves.
DECK_SIZE_M = (3.0, 3.0, 0.2)
DECK_MASS_KG = 0.0  # fixed base: the deck is kinematic


@dataclass(frozen=True)
class Quadrotor:
    """Sec. 3.1: the drone, a 1.5 kg quadrotor of the Vertex One's class (a box body)."""

    mass_kg: float = 1.5  # Implementation detail: a 1-2 kg quadrotor (the range)
    size_m: tuple = (0.30, 0.30, 0.08)  # box body, arm tip to arm tip
    thrust_to_weight: float = 2.0  # maximum collective thrust = 2 m g
    max_rate_radps: tuple = (3.0, 3.0, 1.5)  # roll, pitch, yaw rate at action +-1
    rate_gain_per_s: float = 20.0  # rate controller bandwidth: tau = I k (w_des - w)
    cda_m2: float = 0.05  # drag area of the body (DESIGN 5: a documented constant)
    capture_offset_m: float = 0.05  # capture point this far below the centre (body -z)

    @property
    def inertia_kgm2(self):
        """Diagonal inertia of a solid box of the body's size."""
        x, y, z = self.size_m
        m = self.mass_kg / 12.0
        return np.array([m * (y * y + z * z), m * (x * x + z * z), m * (x * x + y * y)])

    @property
    def max_thrust_n(self):
        return self.thrust_to_weight * self.mass_kg * GRAVITY_MPS2


QUADROTOR = Quadrotor()


def dh_transform(theta, d, a, alpha):
    """Standard DH: T = Rz(theta) Tz(d) Tx(a) Rx(alpha), batched over theta (...) -> (..., 4, 4)."""
    K_cos, K_sin, K_one = _dh_factors(d, a, alpha)
    theta = np.asarray(theta, dtype=float)[..., None, None]
    return np.cos(theta) * K_cos + np.sin(theta) * K_sin + K_one


def _dh_factors(d, a, alpha):
    """Rz(theta) C = cos(theta) Ec C + sin(theta) Es C + E1 C with C = Tz(d) Tx(a) Rx(alpha):
    the three constant (4, 4) factors, so that a batch of DH transforms is three array ops."""
    ca, sa = np.cos(alpha), np.sin(alpha)
    C = np.array([[1.0, 0.0, 0.0, a], [0.0, ca, -sa, 0.0], [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]])
    Ec = np.diag([1.0, 1.0, 0.0, 0.0])
    Es = np.zeros((4, 4))
    Es[0, 1], Es[1, 0] = -1.0, 1.0
    E1 = np.diag([0.0, 0.0, 1.0, 1.0])
    return Ec @ C, Es @ C, E1 @ C


_UR10_FACTORS = np.array([_dh_factors(*row) for row in UR10_DH]).transpose(1, 0, 2, 3)  # (3, 6, 4, 4)


def cross(a, b):
    """Cross product of (..., 3) arrays (np.cross is several times slower on small batches)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def ur10_frames(q):
    """UR10 forward kinematics: the 7 DH frames T_0^0 .. T_0^6 in the base frame, (N, 7, 4, 4)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))[:, :, None, None]  # (N, 6, 1, 1)
    K_cos, K_sin, K_one = _UR10_FACTORS
    links = np.cos(q) * K_cos + np.sin(q) * K_sin + K_one  # (N, 6, 4, 4): T_{i-1}^i
    frames = np.empty(q.shape[:1] + (7, 4, 4))
    frames[:, 0] = np.eye(4)
    frames[:, 1] = links[:, 0]
    for i in range(1, 6):
        frames[:, i + 1] = frames[:, i] @ links[:, i]
    return frames


def ur10_fk(q):
    """UR10 forward kinematics: end-effector (flange) position (N, 3) and rotation (N, 3, 3)."""
    T = ur10_frames(q)[:, 6]
    return T[:, :3, 3], T[:, :3, :3]


def ur10_jacobian(frames):
    """Geometric Jacobian of the flange in the base frame from ``ur10_frames``: (N, 6, 6),
    rows v (3) then w (3); column i is (z_i x (p_ee - p_i), z_i) for revolute joint i."""
    z = frames[:, :6, :3, 2]  # (N, 6, 3) joint axes
    p = frames[:, :6, :3, 3]  # (N, 6, 3) joint origins
    p_ee = frames[:, 6, None, :3, 3]  # (N, 1, 3)
    J = np.empty(frames.shape[:1] + (6, 6))
    J[:, :3, :] = cross(z, p_ee - p).transpose(0, 2, 1)
    J[:, 3:, :] = z.transpose(0, 2, 1)
    return J


def _rpy_of(R):
    """URDF roll-pitch-yaw (R = Rz(y) Ry(p) Rx(r)) of a rotation matrix."""
    pitch = np.arcsin(-np.clip(R[2, 0], -1.0, 1.0))
    roll = np.arctan2(R[2, 1], R[2, 2])
    yaw = np.arctan2(R[1, 0], R[0, 0])
    return roll, pitch, yaw


def _origin(T):
    r, p, y = _rpy_of(T[:3, :3])
    x, yy, z = T[:3, 3]
    return f'<origin xyz="{x:.9g} {yy:.9g} {z:.9g}" rpy="{r:.9g} {p:.9g} {y:.9g}"/>'


def _capsule(start, end, radius):
    """A cylinder between two points of a link frame, as URDF visual+collision XML."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    length = float(np.linalg.norm(end - start))
    if length < 1e-9:
        return ""
    axis = (end - start) / length
    # rotation taking +z onto the segment's axis
    pitch = np.arccos(np.clip(axis[2], -1.0, 1.0))
    yaw = np.arctan2(axis[1], axis[0])
    mid = (start + end) / 2
    origin = (f'<origin xyz="{mid[0]:.9g} {mid[1]:.9g} {mid[2]:.9g}" '
              f'rpy="0 {pitch:.9g} {yaw:.9g}"/>')
    geom = f'<geometry><cylinder radius="{radius}" length="{length:.9g}"/></geometry>'
    return f"<visual>{origin}{geom}</visual><collision>{origin}{geom}</collision>"


def _inertial(mass, length, radius):
    ixx = mass * (3 * radius**2 + max(length, radius) ** 2) / 12.0
    izz = mass * radius**2 / 2.0
    return (f'<inertial><origin xyz="0 0 0"/><mass value="{mass}"/>'
            f'<inertia ixx="{ixx:.6g}" iyy="{ixx:.6g}" izz="{izz:.6g}" ixy="0" ixz="0" iyz="0"/>'
            f"</inertial>")


def ur10_urdf():
    """URDF text of the UR10 on its deck, built from the DH table.

    Link k (child of joint k) is the DH frame k-1 turned by q_k about its z axis; joint k+1
    then sits at Tz(d_k) Tx(a_k) Rx(alpha_k) in it, so PyBullet's link frames are exactly the
    DH frames of :func:`ur10_frames` (the test checks it to < 1 mm).
    """
    dx, dy, dz = DECK_SIZE_M
    parts = ['<?xml version="1.0"?>', '<robot name="ur10_on_deck">',
             f'<link name="deck"><inertial><origin xyz="0 0 0"/><mass value="{DECK_MASS_KG}"/>'
             '<inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>'
             f'<visual><origin xyz="0 0 {-dz / 2}"/><geometry><box size="{dx} {dy} {dz}"/>'
             '</geometry></visual>'
             f'<collision><origin xyz="0 0 {-dz / 2}"/><geometry><box size="{dx} {dy} {dz}"/>'
             '</geometry></collision></link>']
    parent, joint_origin = "deck", np.eye(4)
    for k, name in enumerate(UR10_JOINT_NAMES):
        d, a, alpha = UR10_DH[k]
        link = f"{name}_link"
        body = _capsule((0, 0, 0), (0, 0, d), UR10_LINK_RADIUS_M) + _capsule(
            (0, 0, d), (a, 0, d), UR10_LINK_RADIUS_M)
        parts.append(f'<link name="{link}">{_inertial(UR10_LINK_MASS_KG[k], abs(d) + abs(a), UR10_LINK_RADIUS_M)}'
                     f"{body}</link>")
        parts.append(
            f'<joint name="{name}_joint" type="revolute"><parent link="{parent}"/>'
            f'<child link="{link}"/>{_origin(joint_origin)}<axis xyz="0 0 1"/>'
            f'<limit lower="{-UR10_JOINT_LIMIT_RAD:.9g}" upper="{UR10_JOINT_LIMIT_RAD:.9g}" '
            f'effort="{UR10_MAX_TORQUE_NM[k]}" velocity="{UR10_MAX_SPEED_RADPS[k]}"/></joint>')
        parent = link
        joint_origin = dh_transform(0.0, d, a, alpha)
    parts.append('<link name="ee_link"><inertial><origin xyz="0 0 0"/><mass value="0.01"/>'
                 '<inertia ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial>'
                 "</link>")
    parts.append(f'<joint name="ee_fixed_joint" type="fixed"><parent link="{parent}"/>'
                 f'<child link="ee_link"/>{_origin(joint_origin)}</joint>')
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


def quadrotor_urdf(quad=QUADROTOR):
    """URDF text of the quadrotor: one box body with the mass and inertia of ``Quadrotor``."""
    x, y, z = quad.size_m
    ixx, iyy, izz = quad.inertia_kgm2
    box = f'<geometry><box size="{x} {y} {z}"/></geometry>'
    return (f'<?xml version="1.0"?>\n<robot name="quadrotor"><link name="body">'
            f'<inertial><origin xyz="0 0 0"/><mass value="{quad.mass_kg}"/>'
            f'<inertia ixx="{ixx:.6g}" iyy="{iyy:.6g}" izz="{izz:.6g}" ixy="0" ixz="0" iyz="0"/>'
            f"</inertial><visual>{box}<material name=\"orange\"><color rgba=\"1 0.5 0 1\"/>"
            f"</material></visual><collision>{box}</collision></link></robot>\n")


def write_assets():
    """Write ``assets/ur10.urdf`` and ``assets/quadrotor.urdf`` from the tables above."""
    os.makedirs(ASSET_DIR, exist_ok=True)
    for path, text in ((UR10_URDF, ur10_urdf()), (QUADROTOR_URDF, quadrotor_urdf())):
        with open(path, "w") as f:
            f.write(text)


if __name__ == "__main__":
    write_assets()
    print(f"wrote {UR10_URDF} and {QUADROTOR_URDF}")
