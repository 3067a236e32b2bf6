"""Is the wind adversary attacking? Its state in training, and the constant winds it can fall to.

Sec. 3.5 says the bidirectional curriculum keeps the adversary from "diverging to trivial
extremes". One such extreme is a constant wind in a corner of the action box: the wind
agent's mean action at +-1 on every axis whatever the state, a fixed push plus turbulence,
which Team A learns to beat while staying open to other winds. These functions measure how
close a wind agent is to that, from its mean and sampled actions over a batch of states, and
give the 8 corners of the box as winds that ``attack`` holds against a frozen Team A.

| quantity                                           | code name          | units |
|----------------------------------------------------|--------------------|-------|
| share of sampled action components outside [-1, 1] (the env clips them) | ``clipped``   | 1 |
| share of mean action components with abs > 0.95   | ``saturated``      | 1     |
| per-axis std of the mean action over the states, averaged over the 3 axes | ``spread`` | 1 |
| mean speed of the target wind V_max tanh(clip(a)) of the sampled actions | ``target_mps`` | m/s |
| per-axis std of the mean action over the states an attack visits | ``wind_spread_x`` ... | 1 |
| a population's members: each one's average mean action; the spread within a member | ``wind_member_means``, ``wind_member_spread`` | 1 |
| the 8 corners of the action box, sign patterns of (x, y, z) | ``CORNERS``  | 1     |
"""

import itertools

import numpy as np

from wind import target_wind

SATURATED = 0.95  # a mean action component beyond this is in the box's edge (tanh(1.83) = 0.95)
DIAGNOSTIC_KEYS = ("wind_clipped", "wind_saturated", "wind_spread", "wind_target_mps")
PLAYED_KEYS = ("wind_saturated", "wind_spread_x", "wind_spread_y", "wind_spread_z",  # ``played_state``
               "wind_member_means", "wind_member_spread")
# The corners of [-1, 1]^3 as held wind actions, named by their signs: "corner+-+" is (+1, -1, +1).
CORNERS = {"corner" + "".join("+" if s > 0 else "-" for s in signs): np.array(signs, dtype=float)
           for signs in itertools.product((1.0, -1.0), repeat=3)}

# The winds ``attack`` plays (attack.py; here, light, for the command line's flags), and its defaults.
WINDS = ("zero", "dr", "push-away", "push-along-velocity", *CORNERS, "learned", "fresh")
WORST_CORNER = "worst-corner"  # the row of the corner that left Team A the least success; ``corner`` names it
SNAPSHOT_WINDS = tuple(w for w in WINDS if w != "fresh")  # along stage 3: no fresh agent per snapshot
# what the summary, the claim and the attack figure report: the corners by the worst of them
REPORTED_WINDS = ("zero", "dr", "push-away", "push-along-velocity", WORST_CORNER, "learned", "fresh")
# One member of a population alone in every env, "learned-m0" ... (opt-in: never a default wind):
# the gate asks whether the hardest member, not the members' average, is as hard as a corner.
MAX_MEMBERS = 8
MEMBER_WINDS = tuple(f"{agent}-m{k}" for agent in ("learned", "fresh") for k in range(MAX_MEMBERS))
FRESH_STEPS, ATTACK_EPISODES = 2_000_000, 512  # the defaults of attack's --steps and --episodes
FRESH_WIND = "fresh_wind.pt"  # the fresh agent's actor, saved beside attack.csv (``--fresh-wind`` replays it)


def diagnostics(mean, sampled, v_max):
    """The wind agent's state over a batch of its decisions: ``mean`` (B, 3) its mean actions,
    ``sampled`` (B, 3) the actions it sampled there, ``v_max`` the stage's wind-speed limit (m/s).
    Returns ``DIAGNOSTIC_KEYS`` -> float (NaN for an empty batch).

    A wind that blows one corner whatever the state reads saturated 1 and spread 0; a wind
    whose mean moves with the state has a spread of the order of its range over the states.
    """
    mean, sampled = np.asarray(mean, dtype=float), np.asarray(sampled, dtype=float)
    if len(mean) == 0:
        return dict.fromkeys(DIAGNOSTIC_KEYS, float("nan"))
    speed = np.linalg.norm(target_wind(sampled, v_max), axis=-1)
    return {"wind_clipped": float(np.mean(np.abs(sampled) > 1.0)),
            "wind_saturated": float(np.mean(np.abs(mean) > SATURATED)),
            "wind_spread": float(np.mean(np.std(mean, axis=0))),
            "wind_target_mps": float(np.mean(speed))}


def played_state(means, members=1):
    """How a wind agent played at its mean over an attack: ``means`` (T, N, 3) the mean actions it
    gave at each of T steps to N envs (or (B, 3)). Returns the share of them in the box's edge and
    the spread of each axis over the states (std; a constant wind has 0 on every axis). For a
    population (``members`` > 1, env i played by member i % members) also each member's average
    mean action (``wind_member_means``, "x y z | x y z ...": members that each blow their own
    corner differ in sign) and the spread within a member, per axis averaged over the members
    (``wind_member_spread``, "x y z"), which the pooled spread, counting the members'
    differences, is not."""
    means = np.asarray(means, dtype=float)
    pooled = means.reshape(-1, 3)
    spread = np.std(pooled, axis=0)
    row = {"wind_saturated": float(np.mean(np.abs(pooled) > SATURATED)),
           **{f"wind_spread_{axis}": float(s) for axis, s in zip("xyz", spread)},
           "wind_member_means": "", "wind_member_spread": ""}
    if members > 1:
        own = [means[:, k::members].reshape(-1, 3) for k in range(members)]  # (T * N / K, 3) each
        row["wind_member_means"] = " | ".join(" ".join(f"{v:+.2f}" for v in m.mean(axis=0)) for m in own)
        row["wind_member_spread"] = " ".join(f"{v:.3f}" for v in np.mean([np.std(m, axis=0) for m in own], axis=0))
    return row


def member_wind(name):
    """(agent, member) of a ``MEMBER_WINDS`` name: "learned-m2" -> ("learned", 2); None for another wind."""
    agent, sep, k = name.rpartition("-m")
    return (agent, int(k)) if sep and name in MEMBER_WINDS else None


def corner_wind(name, scale=1.0):
    """The wind that holds corner ``name`` of ``CORNERS`` (``scale`` x its signs) at every step:
    obs -> action (N, 3)."""
    signs = scale * np.asarray(CORNERS[name], dtype=float)

    def wind(obs):
        return np.broadcast_to(signs, (len(obs["wind"]), 3)).copy()
    return wind


def worst_corner(rows):
    """Of the corner rows of an attack (dicts with ``wind`` and ``success``), the one that leaves
    Team A the least success (the first such in ``CORNERS``' order on a tie); None without any."""
    corners = [r for r in rows if r["wind"] in CORNERS]
    if not corners:
        return None
    order = list(CORNERS)
    return min(corners, key=lambda r: (float(r["success"]), order.index(r["wind"])))
