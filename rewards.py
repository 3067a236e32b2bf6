"""Appendix D: the active reward terms of Team A (drone + arm) and Team B (wind).

Each term is one pure function of batched state arrays (leading axis N) that returns the
*unweighted* term, (N,); :func:`team_rewards` weights them with ``RewardWeights`` (Appendix D's
weights) and returns every weighted term by name, so that training can log them one by one.
Per-step terms are scaled by the control step dt (DESIGN 10) so that an episode's return
stays in a sane range; one-off terms (magnet, crash, attrition) are not.

The paper gives each term's name, weight and active condition only; the forms below are the
ones DESIGN 10 fixes (each marked ``Implementation detail`` where it is our choice). The
one-off terms are weights times an outcome flag, with no function of their own: Team A's
``magnet_reward`` (the success step) and the kit's ``crash_penalty``, Team B's
``wind_crash_bonus`` (any crash) and ``wind_attrition`` (a time-out). Through ``zero_sum`` a
crash pays the wind twice (``wind_crash_pay``).

| symbol              | code name              | units |
|---------------------|------------------------|-------|
| d                   | ``dist_m``             | m     |
| v_b                 | ``drone_vel``          | m/s   |
| z_drone, z_ee       | ``drone_up``, ``ee_axis`` | -  |
| q - q_0             | ``joint_dev``          | rad   |
| r_A, r_B            | ``rewards["A"]``, ``rewards["B"]`` | - |
"""

from dataclasses import dataclass, fields

import numpy as np


@dataclass(frozen=True)
class RewardWeights:
    """Appendix D, Table 4: the weight of every active reward term."""

    distance_to_goal: float = 30.0  # A, always
    proximity_bonus: float = 25.0  # A, d < 0.25 m
    smooth_landing: float = 18.0  # A, d < 0.25 m and sum v_b^2 < 10
    time_shaping: float = 0.5  # A, always
    alignment_reward: float = 2.5  # A, d < 0.90 m
    magnet_reward: float = 1000.0  # A, sustained capture (the success step)
    orientation: float = 2.5  # A (arm), always
    arm_go_safe: float = 0.1  # A (arm), far + unsafe
    arm_hold_still: float = 0.08  # A (arm), far + safe
    arm_near_jitter: float = 0.025  # A (arm), near (penalty)
    # Implementation detail: Appendix D lists no crash penalty for Team A; DESIGN 12 asks for
    # "a clear penalty at a crash". It mirrors wind_crash_bonus.
    crash_penalty: float = 25.0  # A, at a crash (not in the paper)
    zero_sum: float = 1.0  # B: -r_A, always
    wind_distance: float = 3.0  # B, always
    wind_instability: float = 2.0  # B, always
    wind_misalignment: float = 2.0  # B, always
    # Implementation detail: paid on every crash (bounds, deck, arm, flip); the paper's
    # condition reads "drone OOB", and any crash ends the episode the wind is paid to end.
    wind_crash_bonus: float = 25.0  # B, drone crashed
    wind_attrition: float = 8.0  # B, timeout without capture
    wind_force_penalty: float = 0.1  # B, always (penalty)


REWARD_WEIGHTS = RewardWeights()
TEAM_A_TERMS = tuple(f.name for f in fields(RewardWeights))[:11]
TEAM_B_TERMS = tuple(f.name for f in fields(RewardWeights))[11:]

DISTANCE_SCALE_M = 0.8  # DESIGN 10: distance reward 1 - tanh(d / 0.8)
PROXIMITY_RADIUS_M = 0.25  # Appendix D: proximity and smooth-landing condition
SMOOTH_SPEED_SQ = 10.0  # Appendix D: sum v_b^2 < 10
NEAR_RADIUS_M = 0.90  # Appendix D: alignment condition; also the arm's near/far split
# Implementation detail: the arm is "safe" when every joint is within 0.3 rad of upright.
SAFE_JOINT_DEV_RAD = 0.3


def distance_to_goal(dist_m):
    """Appendix D, distance_to_goal: 1 - tanh(d / 0.8), always on."""
    return 1.0 - np.tanh(dist_m / DISTANCE_SCALE_M)


def proximity_bonus(dist_m):
    """Appendix D, proximity_bonus: indicator d < 0.25 m."""
    return (dist_m < PROXIMITY_RADIUS_M).astype(float)


def smooth_landing(dist_m, drone_vel):
    """Appendix D, smooth_landing: indicator d < 0.25 m and sum v_b^2 < 10."""
    slow = np.sum(drone_vel**2, axis=-1) < SMOOTH_SPEED_SQ
    return ((dist_m < PROXIMITY_RADIUS_M) & slow).astype(float)


def time_shaping(step, episode_steps):
    """Appendix D, time_shaping: 1 - t / T, decaying with elapsed time.

    Implementation detail: a linear decay from 1 at the start to 0 at the time limit.
    """
    return 1.0 - np.asarray(step, float) / episode_steps


def alignment_reward(dist_m, drone_up, ee_axis):
    """Appendix D, alignment_reward: z_drone . z_ee while d < 0.90 m."""
    return np.where(dist_m < NEAR_RADIUS_M, np.sum(drone_up * ee_axis, axis=-1), 0.0)


def orientation(ee_axis):
    """Appendix D, orientation (arm): z_ee . up, the tool facing the sky to receive the drone."""
    return ee_axis[:, 2].copy()


def arm_go_safe(dist_m, joint_dev):
    """Appendix D, arm_go_safe: far + unsafe: -|q - q_0| (back towards upright)."""
    dev = np.linalg.norm(joint_dev, axis=-1)
    return np.where((dist_m >= NEAR_RADIUS_M) & (dev >= SAFE_JOINT_DEV_RAD), -dev, 0.0)


def arm_hold_still(dist_m, joint_dev, joint_vel):
    """Appendix D, arm_hold_still: far + safe: -|qdot|^2 (keep still while waiting)."""
    dev = np.linalg.norm(joint_dev, axis=-1)
    still = -np.sum(joint_vel**2, axis=-1)
    return np.where((dist_m >= NEAR_RADIUS_M) & (dev < SAFE_JOINT_DEV_RAD), still, 0.0)


def arm_near_jitter(dist_m, arm_action, prev_arm_action):
    """Appendix D, arm_near_jitter: near: -|a_t - a_{t-1}|^2 (a penalty on jerky targets)."""
    jitter = -np.sum((arm_action - prev_arm_action) ** 2, axis=-1)
    return np.where(dist_m < NEAR_RADIUS_M, jitter, 0.0)


def wind_distance(dist_m):
    """Appendix D, wind_distance: tanh(d / 0.8), the wind's pay for keeping the drone away."""
    return np.tanh(dist_m / DISTANCE_SCALE_M)


def wind_instability(drone_up):
    """Appendix D, wind_instability: 1 - z_drone . up, the drone's tilt."""
    return 1.0 - drone_up[:, 2]


def wind_misalignment(drone_up, ee_axis):
    """Appendix D, wind_misalignment: 1 - z_drone . z_ee."""
    return 1.0 - np.sum(drone_up * ee_axis, axis=-1)


def wind_force_penalty(wind_force):
    """Appendix D, wind_force_penalty: -|F_wind|^2, the wind pays for the force it spends."""
    return -np.sum(wind_force**2, axis=-1)


def wind_crash_pay(weights=REWARD_WEIGHTS):
    """What a crash pays Team B: its own ``wind_crash_bonus`` and Team A's ``crash_penalty``,
    which reaches r_B through ``zero_sum`` (-r_A): 25 + 25 = 50 with the default weights."""
    return weights.wind_crash_bonus + weights.zero_sum * weights.crash_penalty


def team_rewards(s, dt, weights=REWARD_WEIGHTS):
    """Appendix D: weighted terms of both teams from a dict of state arrays ``s``.

    ``s`` holds ``dist_m``, ``drone_vel``, ``drone_up``, ``ee_axis``, ``joint_dev``,
    ``joint_vel``, ``arm_action``, ``prev_arm_action``, ``wind_force``, ``step``,
    ``episode_steps`` and the outcome flags ``success``, ``crash``, ``timeout`` (N,).
    Returns (r_A (N,), r_B (N,), terms: name -> weighted (N,)).
    """
    w, d = weights, s["dist_m"]
    terms = {
        "distance_to_goal": w.distance_to_goal * dt * distance_to_goal(d),
        "proximity_bonus": w.proximity_bonus * dt * proximity_bonus(d),
        "smooth_landing": w.smooth_landing * dt * smooth_landing(d, s["drone_vel"]),
        "time_shaping": w.time_shaping * dt * time_shaping(s["step"], s["episode_steps"]),
        "alignment_reward": w.alignment_reward * dt * alignment_reward(d, s["drone_up"], s["ee_axis"]),
        "magnet_reward": w.magnet_reward * s["success"].astype(float),
        "orientation": w.orientation * dt * orientation(s["ee_axis"]),
        "arm_go_safe": w.arm_go_safe * dt * arm_go_safe(d, s["joint_dev"]),
        "arm_hold_still": w.arm_hold_still * dt * arm_hold_still(d, s["joint_dev"], s["joint_vel"]),
        "arm_near_jitter": w.arm_near_jitter * dt * arm_near_jitter(d, s["arm_action"], s["prev_arm_action"]),
        "crash_penalty": -w.crash_penalty * s["crash"].astype(float),
    }
    r_a = sum(terms[k] for k in TEAM_A_TERMS)
    terms.update({
        "zero_sum": -w.zero_sum * r_a,
        "wind_distance": w.wind_distance * dt * wind_distance(d),
        "wind_instability": w.wind_instability * dt * wind_instability(s["drone_up"]),
        "wind_misalignment": w.wind_misalignment * dt * wind_misalignment(s["drone_up"], s["ee_axis"]),
        "wind_crash_bonus": w.wind_crash_bonus * s["crash"].astype(float),
        "wind_attrition": w.wind_attrition * s["timeout"].astype(float),
        "wind_force_penalty": w.wind_force_penalty * dt * wind_force_penalty(s["wind_force"]),
    })
    r_b = sum(terms[k] for k in TEAM_B_TERMS)
    return r_a, r_b, terms
