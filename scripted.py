"""The classical reference controllers: a PD drone controller that flies the capture point to
the goal, the yardstick every learned Team A is held against (``eval --policy scripted``).

Implementation detail: the paper has no scripted controller; this one tells whether the task
and its outcome rules can be solved before any learning is blamed (DESIGN 12).
"""

import numpy as np

from task import (
    ARM_ACT_DIM,
    ARM_OBS,
    DRONE_ACT_DIM,
    DRONE_OBS,
    GOAL_ABOVE_EE_M,
    WIND_ACT_DIM,
)
from constants import GRAVITY_MPS2
from control import matvec, quat_to_matrix
from robots import QUADROTOR, cross

# Implementation detail: gains of the classical reference controller (not in the paper).
SCRIPTED_KP, SCRIPTED_KD, SCRIPTED_KATT = 4.0, 3.0, 8.0
SCRIPTED_MAX_TILT_RAD = 0.6


def scripted_policy(obs, quad=QUADROTOR):
    """Classical reference: a PD drone controller flying the capture point to the goal.

    The drone's desired acceleration is a PD law on the capture point's error to the goal
    (``GOAL_ABOVE_EE_M`` above the observed flange), plus gravity, minus the observed wind
    force over the mass; its direction is the desired body z axis (tilt limited), its
    projection on the body z axis the collective thrust, and a P law on the tilt error gives
    the body rates. The arm holds its upright pose (action 0) and the wind action is 0.
    Returns an action dict for ``CatchEnv.step``.
    """
    d = obs["drone"]
    n = len(d)
    R = quat_to_matrix(d[:, DRONE_OBS["quat"]])
    capture = d[:, DRONE_OBS["pos"]] - quad.capture_offset_m * R[:, :, 2]
    goal = d[:, DRONE_OBS["ee_pos"]] + [0.0, 0.0, GOAL_ABOVE_EE_M]
    acc = SCRIPTED_KP * (goal - capture) - SCRIPTED_KD * d[:, DRONE_OBS["lin_vel"]]
    acc -= d[:, DRONE_OBS["wind_force"]] / quad.mass_kg
    horizontal = np.linalg.norm(acc[:, :2], axis=1, keepdims=True)
    acc[:, 2] = np.maximum(acc[:, 2] + GRAVITY_MPS2, 0.2 * GRAVITY_MPS2)
    limit = np.tan(SCRIPTED_MAX_TILT_RAD) * acc[:, 2:3]
    acc[:, :2] *= np.minimum(1.0, limit / np.maximum(horizontal, 1e-9))
    z_des = acc / np.linalg.norm(acc, axis=1, keepdims=True)
    thrust = quad.mass_kg * np.sum(acc * R[:, :, 2], axis=1)
    z_des_body = matvec(R.transpose(0, 2, 1), z_des)  # R^T z_des
    tilt_axis = cross(np.array([0.0, 0.0, 1.0]), z_des_body)  # body frame rotation towards z_des
    rates = np.zeros((n, 3))
    rates[:, :2] = SCRIPTED_KATT * tilt_axis[:, :2]
    drone = np.zeros((n, DRONE_ACT_DIM))
    drone[:, 0] = thrust / (quad.mass_kg * GRAVITY_MPS2) - 1.0
    drone[:, 1:] = rates / np.asarray(quad.max_rate_radps)
    return {"drone": np.clip(drone, -1, 1), "arm": np.zeros((n, ARM_ACT_DIM)),
            "wind": np.zeros((n, WIND_ACT_DIM))}


def scripted_goal_velocity_policy(obs):
    """The scripted controller with its D term on the drone's velocity relative to the goal's,
    which it reads from the arm's obs (the end effector's linear velocity): it can follow a
    goal that the waves move."""
    drone = obs["drone"].copy()
    drone[:, DRONE_OBS["lin_vel"]] -= obs["arm"][:, ARM_OBS["ee_lin_vel"]]
    return scripted_policy({**obs, "drone": drone})
