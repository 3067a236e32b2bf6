"""Held-out winds: winds no method trains on, for the evaluation's battery (DESIGN 8, "Held-out winds").

The paper's out-of-distribution test raises sigma of DR's own training wind. Each family here
changes what the wind is instead, in the evaluation's conditions otherwise (``heldout.py``
plays them; the parameters, with their sources, are the frozen dataclasses below):

- ``gusts``: one discrete 1-cosine gust per episode (``one_minus_cosine``), random direction,
  amplitude and length, starting at a random moment of the hold, on top of the sea state's
  DR turbulence;
- ``prevailing``: a horizontal mean wind already blowing when the episode starts, its speed
  drawn per episode up to V_max, plus the sea state's DR turbulence;
- ``slow``, ``fast``: the DR wind's slow process alone and its fast process alone, each at
  the sea state's full sigma (``HalfFamily``);
- ``strong``: the DR wind under a V_max above training's 13 m/s (``StrongFamily``; played with
  ``sweep.py``'s capped wind).

Every wind is clamped to the stage's V_max (``wind.clamp_magnitude``), as the evaluation's DR
wind is, so that only ``strong`` changes the speed limit. The classes have the DR wind's
interface (``reset(env_ids)``, ``step(sigma, stage, rng)``, ``mean_wind``), so that ``CatchEnv``
steps them in its place; ``rng`` is the env's generator (turbulence noise, drawn as the DR wind
draws it), ``draws`` a generator of their own for each episode's gust or mean wind.

| symbol                                   | code name                      | units |
|------------------------------------------|--------------------------------|-------|
| V_m (gust amplitude)                     | ``amplitude``                  | m/s   |
| d_m (gust length: distance to the peak)  | ``length``                     | m     |
| x = V (t - t_0) (distance into the gust) | ``x``                          | m     |
| V (airspeed of the frozen field)         | ``airspeed_mps``               | m/s   |
| t_0 (gust start)                         | ``start``                      | s     |
| mu (prevailing mean wind)                | ``mean``                       | m/s   |
| sigma, alpha = V dt / L                  | ``sigma``, ``alpha``           | m/s, 1 |
"""

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from wind import WIND, StochasticWind, clamp_magnitude, dryden_stationary_variance, dryden_step, wind_on

# Implementation detail: the hold of an average success, the span a gust starts in. The
# evaluation's successes end at 3.31 s on average (eval.csv's capture_time_s: 3.19-3.45 s over
# the 25 committed runs x 6 sea states) after a hold of 150 steps (3.0 s): it runs from about 0.3 s.
HOLD_SPAN_S = (0.3, 3.3)
# Implementation detail: the battery's sea states, 5 (sigma 7, stage 3's training sigma) and 7
# (16, the first beyond it): two a family keep the battery at 12 conditions, minutes a run.
BATTERY_SEA_STATES = (5, 7)
EVAL_V_MAX = WIND.v_max(3)  # the evaluation's V_max, stage 3's (evaluation.EVAL_STAGE): 13 m/s


@dataclass(frozen=True)
class GustFamily:
    """``gusts``: one 1-cosine gust per episode on the sea state's DR turbulence.

    The shape is MIL-F-8785C (1980), Sec. 3.7.4, "Discrete gust model": v = (V_m / 2)(1 - cos(pi
    x / d_m)) for 0 <= x <= d_m, which the specification holds at V_m beyond d_m (a ramp to a new
    steady wind; MIL-HDBK-1797 repeats it, MATLAB's "Discrete Wind Gust Model" block implements
    it). The kit plays the full 1-cosine pulse of 14 CFR 25.341(a)(2), U = (U_ds / 2)(1 - cos(pi s
    / H)) for 0 <= s <= 2 H, H the gradient distance "for the gust to reach its peak velocity":
    the same rise, mirrored back to 0, so a gust comes and goes within the hold (a wind that
    stays is ``prevailing``'s). Distance becomes time through the frozen-field airspeed, x = V (t -
    t_0), as Taylor's hypothesis makes it in the Dryden model (Sec. 3.2)."""

    # Implementation detail: V_m uniform in [0.5, 1] V_max: a gust of at least half the cap, so
    # that it stands out of sigma-7 turbulence, and at most the cap it is clamped to.
    amplitude_fraction: tuple = (0.5, 1.0)
    # Implementation detail: d_m uniform in [1.25, 5] m: rise times d_m / V of 0.25-1.0 s, from
    # about 12 control steps to a third of the hold. MIL-F-8785C asks for several lengths, each
    # tuned to a natural frequency of the vehicle and its controls, 25.341(a)(3) for a range
    # searched for the critical one; which length is critical for Team A is not measured, so
    # each episode draws one from the range.
    length_m: tuple = (1.25, 5.0)
    airspeed_mps: float = WIND.airspeed_mps  # V of wind.WindConstants (DESIGN 5), the Dryden model's
    start_s: tuple = HOLD_SPAN_S  # t_0 uniform over the hold of an average success
    sea_states: tuple = BATTERY_SEA_STATES


@dataclass(frozen=True)
class PrevailingFamily:
    """``prevailing``: a mean wind blowing from the episode's first step, plus DR turbulence.

    Implementation detail: the direction is horizontal, its azimuth uniform: over open sea the
    mean wind of the surface layer blows along the surface (MIL-F-8785C's mean wind and wind
    shear models are horizontal too); vertical air motion is the turbulence's. The speed is
    uniform in [0, V_max]: the training cap (13 m/s, DESIGN 5), the most a mean wind could be
    under the clamp."""

    speed_fraction: tuple = (0.0, 1.0)  # |mu| / V_max, uniform
    sea_states: tuple = BATTERY_SEA_STATES


@dataclass(frozen=True)
class HalfFamily:
    """``slow`` or ``fast``: one of the DR wind's two Dryden processes alone (Sec. 4.1: L_slow = 2
    L, L_fast = 0.2 L), at ``sigma_fraction`` x the sea state's sigma.

    Implementation detail: the full sigma (``sigma_fraction = 1``). Each half then carries the
    whole variance, sigma^2 / (1 - alpha / 2) per axis, as the DR wind's sum does (about
    sigma^2), so the family moves the variance to one end of the spectrum and leaves the
    wind's strength; at the DR wind's sigma / sqrt(2) a half would also be half as strong."""

    process: str  # "slow" or "fast"
    sigma_fraction: float = 1.0
    sea_states: tuple = BATTERY_SEA_STATES

    def alpha(self, constants=WIND):
        """The process's Dryden factor: ``alpha_slow`` or ``alpha_fast`` of the wind constants."""
        return getattr(constants, f"alpha_{self.process}")


@dataclass(frozen=True)
class StrongFamily:
    """``strong``: the DR wind under a higher V_max. Implementation detail: 18 and 23 m/s,
    the columns of ``sweep.py``'s grid (``SWEEP_V_MAX``) next beyond training's 13 m/s, so that
    the battery's cells are sweep.csv's cells measured with more episodes."""

    v_max_mps: tuple = (18.0, 23.0)
    sea_states: tuple = BATTERY_SEA_STATES


FAMILIES = {"gusts": GustFamily(), "prevailing": PrevailingFamily(), "slow": HalfFamily("slow"),
            "fast": HalfFamily("fast"), "strong": StrongFamily()}


# ----------------------------------------------------------------- the equations
def one_minus_cosine(x, amplitude, length):
    """The 1-cosine gust (``GustFamily``): (V_m / 2)(1 - cos(pi x / d_m)) for 0 <= x <= 2 d_m, 0
    outside; x, V_m, d_m broadcast (m, m/s, m) -> m/s. 0 at both ends, V_m at x = d_m,
    symmetric about it."""
    x = np.asarray(x, dtype=float)
    inside = (x >= 0.0) & (x <= 2.0 * np.asarray(length))
    # V_m times the half of (1 - cos), so that no subnormal V_m underflows at the peak (the same
    # bits as (V_m / 2)(1 - cos) otherwise: halving is exact)
    return np.where(inside, np.asarray(amplitude) * (0.5 * (1.0 - np.cos(np.pi * x / length))), 0.0)


def unit_vectors(rng, n, horizontal=False):
    """(n, 3) unit vectors, uniform on the sphere (normalised Gaussians) or, ``horizontal``,
    on the horizontal circle (uniform azimuth, z = 0)."""
    if horizontal:
        azimuth = rng.uniform(0.0, 2.0 * np.pi, n)
        return np.stack([np.cos(azimuth), np.sin(azimuth), np.zeros(n)], axis=1)
    v = rng.standard_normal((n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def draw_gusts(rng, n, v_max, family=FAMILIES["gusts"]):
    """n gusts of ``family``: amplitude (n,) m/s, length (n,) m, start (n,) s, direction (n, 3)."""
    return {"amplitude": v_max * rng.uniform(*family.amplitude_fraction, n), "length": rng.uniform(*family.length_m, n),
            "start": rng.uniform(*family.start_s, n), "direction": unit_vectors(rng, n)}


def gust_velocity(t, gusts, airspeed):
    """The gusts' wind (n, 3) in m/s at time ``t`` (s, scalar or (n,)) since the episode began."""
    x = airspeed * (np.asarray(t, dtype=float) - gusts["start"])
    return one_minus_cosine(x, gusts["amplitude"], gusts["length"])[:, None] * gusts["direction"]


def draw_prevailing(rng, n, v_max, family=FAMILIES["prevailing"]):
    """n prevailing mean winds (n, 3) in m/s: horizontal, uniform azimuth, speed uniform in
    ``family.speed_fraction`` x V_max."""
    return v_max * rng.uniform(*family.speed_fraction, n)[:, None] * unit_vectors(rng, n, horizontal=True)


def half_stationary_variance(sigma, alpha, family):
    """Per-axis stationary variance of a half (``HalfFamily``): the Dryden recursion's
    (sigma_fraction sigma)^2 / (1 - alpha / 2) (``wind.dryden_stationary_variance``)."""
    return dryden_stationary_variance(family.sigma_fraction * sigma, alpha)


# ----------------------------------------------------------------- the winds
class _TurbulencePlus:
    """The sea state's DR turbulence (``wind.StochasticWind`` unclamped) plus a term of the
    episode's own (``added``), drawn at its first step (``new_episodes``, under that step's
    V_max), the sum clamped to the stage's V_max."""

    def __init__(self, num_envs, draws, constants=WIND):
        unclamped = dataclasses.replace(constants, v_max_mps=(0.0, 0.0, math.inf, math.inf))
        self.turbulence = StochasticWind(num_envs, unclamped)  # clamp(v, inf) returns v bit for bit
        self.constants, self.num_envs, self.draws = constants, num_envs, draws
        self.since = np.zeros(num_envs, dtype=int)  # steps since each episode began

    @property
    def mean_wind(self):
        """The wind agent's ``mean_wind`` observation: the DR wind's (its slow process)."""
        return self.turbulence.mean_wind

    def reset(self, env_ids):
        """A new episode in the environments env_ids (int indices or an (N,) bool mask)."""
        self.turbulence.reset(env_ids)
        self.since[env_ids] = 0

    def step(self, sigma, stage, rng):
        """One step: turbulence + ``added`` at t = steps since the episode began x dt, clamped;
        no wind in stages 0-1 (Appendix A), as the DR wind."""
        if not wind_on(stage):
            self.reset(slice(None))
            return np.zeros((self.num_envs, 3))
        v_max = self.constants.v_max(stage)
        starting = np.flatnonzero(self.since == 0)
        if len(starting):
            self.new_episodes(starting, v_max)
        v = self.turbulence.step(sigma, stage, rng) + self.added(self.since * self.constants.dt_s)
        self.since += 1
        return clamp_magnitude(v, v_max)


class GustWind(_TurbulencePlus):
    """``gusts``: DR turbulence plus one 1-cosine gust per episode (``GustFamily``)."""

    def __init__(self, num_envs, draws, constants=WIND, family=FAMILIES["gusts"]):
        self.family = family
        self.gusts = {"amplitude": np.zeros(num_envs), "length": np.ones(num_envs), "start": np.zeros(num_envs),
                      "direction": np.zeros((num_envs, 3))}
        super().__init__(num_envs, draws, constants)

    def new_episodes(self, ids, v_max):
        for k, v in draw_gusts(self.draws, len(ids), v_max, self.family).items():
            self.gusts[k][ids] = v

    def added(self, t):
        return gust_velocity(t, self.gusts, self.family.airspeed_mps)


class PrevailingWind(_TurbulencePlus):
    """``prevailing``: DR turbulence plus the episode's mean wind (``PrevailingFamily``)."""

    def __init__(self, num_envs, draws, constants=WIND, family=FAMILIES["prevailing"]):
        self.family, self.mean = family, np.zeros((num_envs, 3))
        super().__init__(num_envs, draws, constants)

    @property
    def mean_wind(self):
        """The prevailing mean wind (N, 3), a copy."""
        return self.mean.copy()

    def new_episodes(self, ids, v_max):
        self.mean[ids] = draw_prevailing(self.draws, len(ids), v_max, self.family)

    def added(self, t):
        return self.mean


class HalfWind:
    """``slow`` or ``fast``: one Dryden process of the DR wind alone (``HalfFamily``), clamped."""

    def __init__(self, num_envs, draws=None, constants=WIND, family=FAMILIES["slow"]):
        self.constants, self.num_envs, self.family = constants, num_envs, family
        self.x = np.zeros((num_envs, 3))

    @property
    def mean_wind(self):
        """The process itself (N, 3), a copy, in place of a mean wind (as the DR wind's slow one)."""
        return self.x.copy()

    def reset(self, env_ids):
        self.x[env_ids] = 0.0

    def step(self, sigma, stage, rng):
        """One step of x <- (1 - alpha) x + sigma_fraction sigma sqrt(2 alpha) n, clamped; no
        wind in stages 0-1 (Appendix A)."""
        if not wind_on(stage):
            self.reset(slice(None))
            return np.zeros((self.num_envs, 3))
        noise = rng.standard_normal((self.num_envs, 3))
        self.x = dryden_step(self.x, noise, self.family.sigma_fraction * sigma, self.family.alpha(self.constants))
        return clamp_magnitude(self.x, self.constants.v_max(stage))


def conditions(winds=tuple(FAMILIES), sea_states=None):
    """The battery's conditions (wind, sea state, V_max) for ``winds``, in order: each family at
    ``sea_states`` (default: its own, ``sea_states`` of its parameters) and the evaluation's
    V_max of 13 m/s, ``strong`` at each of its caps. By default the whole battery: 12."""
    out = []
    for w in winds:
        family = FAMILIES[w]
        caps = family.v_max_mps if isinstance(family, StrongFamily) else (EVAL_V_MAX,)
        out += [(w, s, float(v)) for s in (sea_states or family.sea_states) for v in caps]
    return out


def condition_label(wind, sea_state, v_max):
    """A battery condition in words: the wind and sea state, and V_max where it is not the
    evaluation's 13 m/s."""
    return f"{wind}, sea state {sea_state}" + ("" if v_max == EVAL_V_MAX else f", V_max {v_max:g}")


def wind_model(name, draws, constants=WIND):
    """A function num_envs -> the wind of family ``name`` (not ``strong``: it is the DR wind
    under another V_max), its episodes drawn from ``draws``."""
    family = FAMILIES[name]
    cls = {"gusts": GustWind, "prevailing": PrevailingWind, "slow": HalfWind, "fast": HalfWind}[name]
    return lambda num_envs: cls(num_envs, draws, constants, family)
