"""The catch task's rules (Sec. 3.1, Table 1; DESIGN 3-4): what each agent observes and does,
where the drone starts, and how an episode ends. Pure NumPy; ``catch_env.CatchEnv`` applies
them to the PyBullet scenes.

| paper (Sec. 3.1)                       | code name                      | units |
|----------------------------------------|--------------------------------|-------|
| observations 23 / 37 / 19, actions 4 / 6 / 3 | ``DRONE_OBS`` ... ``WIND_ACT`` | named slices |
| goal: "just above the end effector"    | ``GOAL_ABOVE_EE_M``            | m     |
| 0.5 m bubble, speed < 3 m/s, for 3 s   | ``CAPTURE_RADIUS_M``, ``CAPTURE_SPEED_MPS``, ``CAPTURE_HOLD_STEPS`` | m, m/s, steps |
| spawn (Table 1: tight / normal)        | ``sample_spawn``               | m     |
| success / crash / timeout              | ``episode_outcome``, ``crash_cause`` | - |
"""

import numpy as np

from constants import EPISODE_STEPS

GOAL_ABOVE_EE_M = 0.4  # DESIGN 4: "a point just above the end effector" (world up)
CAPTURE_RADIUS_M = 0.5  # Sec. 3.1: 0.5 m bubble
CAPTURE_SPEED_MPS = 3.0  # Sec. 3.1: speed < 3 m/s
CAPTURE_HOLD_STEPS = 150  # Sec. 3.1: 3 s at 50 Hz
ARM_SAFE_LINKS = (3, 4, 5, 6)  # Implementation detail: the wrist and tool may touch the drone (the catch)
METHODS = ("harl-ac", "dr", "baseline-ss4")
# Sec. 3.5 / 4.1: how sigma moves within a stage. HARL-AC's bidirectional rule keeps the
# adversary's win rate near 30 % within [sigma_min, sigma_max]; DR holds Table 1's sigma.
SIGMA_RULES = ("bidirectional", "fixed")
# The 2 x 2 ablation of HARL-AC against DR (wind: learned or random; sigma: bidirectional or
# fixed): the two cells that are not the paper's methods, as ``reproduce`` names their runs.
ABLATION_CELLS = {"harl-ac-fixed-sigma": ("harl-ac", "fixed"), "dr-bidirectional-sigma": ("dr", "bidirectional")}
VARIANTS = (*METHODS, *ABLATION_CELLS)  # the reproduction: ``reproduce --methods``' default
# The kit's variants (not the paper's), each a name for TrainConfig fields beyond the method and
# the sigma rule, which ``reproduce --methods NAME`` trains as a method beside the others.
# harl-ac-gust: the learned wind with the authority to gust (tau_mean 0.5 s, a_max 16 m/s^2),
# Sec. 3.5's rule moving that authority while sigma holds Table 1's, the restart retreat rule
# (results/experiments/authority-schedule). harl-ac-gust-corners: the same, its wind 8 members
# kept apart, started on the 8 corners of the action box, their means able to pass its edge
# (``HAPPOConfig.member_init``, ``mean_scale``; results/experiments/wind-search).
GUST = {"method": "harl-ac", "sigma_rule": "fixed", "authority_rule": "bidirectional",
        "wind_tau_mean_s": 0.5, "wind_a_max_mps2": 16.0, "retreat_rule": "restart"}
KIT_VARIANTS = {"harl-ac-gust": GUST,
                "harl-ac-gust-corners": {**GUST, "wind_happo": {"members": 8, "crowding_coef": 1.0,
                                                                "member_init": "corners", "mean_scale": 1.5}}}
# the fields that name a variant: a config that matches one of KIT_VARIANTS in all of them (the
# unnamed at their defaults; wind_happo at the method's, ``config.WIND_HAPPO``) is that variant
VARIANT_KEYS = ("authority_rule", "wind_tau_mean_s", "wind_a_max_mps2", "retreat_rule", "wind_search",
                "wind_search_every", "wind_search_margin", "wind_happo")
NAMED = (*VARIANTS, *KIT_VARIANTS)  # what ``reproduce --methods`` takes
CRASH_CAUSES = ("none", "bounds", "deck", "arm", "flip")


def default_sigma_rule(method):
    """The sigma rule of a method as the paper has it: bidirectional for HARL-AC, fixed otherwise."""
    return "bidirectional" if method == "harl-ac" else "fixed"


def variant_parts(name):
    """(method, sigma rule) of a name of ``NAMED``: a method with its own rule, an ablation cell
    or a kit variant."""
    if name in KIT_VARIANTS:
        return KIT_VARIANTS[name]["method"], KIT_VARIANTS[name]["sigma_rule"]
    if name in ABLATION_CELLS:
        return ABLATION_CELLS[name]
    if name in METHODS:
        return name, default_sigma_rule(name)
    raise ValueError(f"{name!r} is none of {', '.join(NAMED)}.")


def variant_fields(name):
    """The TrainConfig fields of a name of ``NAMED`` (its method and sigma rule, and a kit
    variant's own)."""
    method, sigma_rule = variant_parts(name)
    return {"method": method, "sigma_rule": sigma_rule, **KIT_VARIANTS.get(name, {})}


def variant_name(method, sigma_rule):
    """The name of ``VARIANTS`` for a run of ``method`` under ``sigma_rule`` (``variant_parts``' inverse)."""
    if sigma_rule == default_sigma_rule(method):
        return method
    return next(k for k, v in ABLATION_CELLS.items() if v == (method, sigma_rule))


def layout(*fields):
    """Named index slices of an observation or action layout: name -> slice, and the size."""
    slices, start = {}, 0
    for name, size in fields:
        slices[name] = slice(start, start + size)
        start += size
    return slices, start


# DESIGN 3: observation layouts (23 / 37 / 19) and action layouts (4 / 6 / 3).
DRONE_OBS, DRONE_OBS_DIM = layout(("pos", 3), ("quat", 4), ("lin_vel", 3), ("ang_vel", 3),
                                  ("prev_action", 4), ("ee_pos", 3), ("wind_force", 3))
ARM_OBS, ARM_OBS_DIM = layout(("joint_pos", 6), ("joint_vel", 6), ("ee_pos", 3), ("ee_quat", 4),
                              ("ee_lin_vel", 3), ("ee_ang_vel", 3), ("prev_action", 6),
                              ("drone_pos", 3), ("wind", 3))
WIND_OBS, WIND_OBS_DIM = layout(("goal_delta", 3), ("drone_lin_vel", 3), ("drone_ang_vel", 3),
                                ("drone_quat", 4), ("ee_pos", 3), ("mean_wind", 3))
DRONE_ACT, DRONE_ACT_DIM = layout(("thrust", 1), ("body_rates", 3))
ARM_ACT, ARM_ACT_DIM = layout(("joint_targets", 6))
WIND_ACT, WIND_ACT_DIM = layout(("wind", 3))
ACT_DIMS = {"drone": DRONE_ACT_DIM, "arm": ARM_ACT_DIM, "wind": WIND_ACT_DIM}


def sample_spawn(rng, n, radius_range_m):
    """Table 1 spawn: offsets from the goal, distance uniform in the stage's range, direction
    uniform on the upper half sphere (Implementation detail: never below the goal, where the
    arm stands)."""
    direction = rng.standard_normal((n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    direction[:, 2] = np.abs(direction[:, 2])
    radius = rng.uniform(radius_range_m[0], radius_range_m[1], size=(n, 1))
    return radius * direction



def crash_cause(out_of_bounds, deck, arm, flip):
    """DESIGN 4: each env's crash cause as an index into ``CRASH_CAUSES`` (0 = none), (N,).

    Where several hold at once the first of bounds, deck, arm, flip is named."""
    cause = np.zeros(len(out_of_bounds), dtype=int)
    for k, flag in ((4, flip), (3, arm), (2, deck), (1, out_of_bounds)):
        cause = np.where(flag, k, cause)
    return cause


def episode_outcome(dist_m, speed_mps, hold, steps, cause, nonfinite):
    """DESIGN 4, Sec. 3.1: the outcome rule of one control step, batched over N envs.

    The capture point counts as inside when it is within ``CAPTURE_RADIUS_M`` of the goal at
    a speed under ``CAPTURE_SPEED_MPS``; ``hold`` counts consecutive inside steps and drops to
    0 outside. Success: ``CAPTURE_HOLD_STEPS`` in a row. Crash: a crash cause (> 0) without
    success (success wins). Timeout: ``steps`` reached ``EPISODE_STEPS`` with neither. An env
    whose physics is not finite has no outcome (the env resets it, and it counts apart).
    dist_m, speed_mps: (N,) floats; hold, steps, cause: (N,) ints; nonfinite: (N,) bools.
    Returns (new hold, success, crash, timeout); at most one of the three is True per env.
    """
    inside = (dist_m < CAPTURE_RADIUS_M) & (speed_mps < CAPTURE_SPEED_MPS)
    hold = np.where(inside, hold + 1, 0)
    success = (hold >= CAPTURE_HOLD_STEPS) & ~nonfinite
    crash = (cause > 0) & ~success & ~nonfinite
    timeout = (steps >= EPISODE_STEPS) & ~success & ~crash & ~nonfinite
    return hold, success, crash, timeout
