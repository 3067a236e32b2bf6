"""Wind: the adversary's mean wind, Dryden turbulence, the DR wind, and the drag they exert.

Implements Sec. 3.2 "Adversarial model" (action -> target wind, Step 1 smoothed mean wind,
Step 2 Dryden turbulence, magnitude clamp), Appendix A (the order of one wind step, and no
wind in stages S <= 1) and the stochastic wind of the DR baseline, Sec. 4.1 (two Dryden
processes with L_slow = 2 L and L_fast = 0.2 L). DESIGN 5 fixes what the paper
leaves open. Every array is batched over environments: leading axis N, vectors (N, 3) in
the world frame (X, Y, Z). Randomness comes in as a numpy.random.Generator or a noise array.

| paper                              | code                          | units        |
|------------------------------------|-------------------------------|--------------|
| a_adv (adversary action)           | action                        | 1            |
| V_max (stage's wind-speed limit)   | v_max, v_max_mps              | m/s          |
| w_target = V_max tanh(a_adv)       | target                        | m/s          |
| mu_wind (mean wind)                | mu                            | m/s          |
| tau = L / V                        | tau, tau_s                    | s            |
| tau_mean (Alg. 1's filter constant)| tau_mean_s                    | s            |
| alpha_ctrl = exp(-dt / tau)        | a_ctrl                        | 1            |
| a_max (mean-wind change limit)     | a_max, a_max_mps2             | m/s^2        |
| x_turb (Dryden turbulence)         | x, x_turb, x_slow, x_fast     | m/s          |
| sigma (turbulence intensity)       | sigma                         | m/s          |
| alpha_dryden = V dt / L            | alpha, alpha_dryden           | 1            |
| L, V (length scale, airspeed)      | length_scale_m, airspeed_mps  | m, m/s       |
| L_slow = 2 L, L_fast = 0.2 L       | slow_scale, fast_scale        | 1            |
| N(0, I) white noise                | noise                         | 1            |
| v_wind (clamped wind velocity)     | v, v_wind                     | m/s          |
| Delta t (control step)             | dt, dt_s                      | s            |
| rho, CdA (quadratic drag)          | rho, cda                      | kg/m^3, m^2  |
"""

from dataclasses import dataclass

import numpy as np

from constants import CONTROL_DT_S

AIR_DENSITY_KGPM3 = 1.225  # rho: DESIGN 5 (sea-level standard atmosphere).


@dataclass(frozen=True)
class WindConstants:
    """Constants of the wind model. The paper gives the equations; the values of L, V, a_max
    and V_max are DESIGN 5's documented choices (tau = L / V a few seconds)."""

    length_scale_m: float = 20.0  # L, Sec. 3.2; DESIGN 5: documented choice
    airspeed_mps: float = 5.0  # V, Sec. 3.2; DESIGN 5: documented choice (tau = 4 s)
    # The adversarial mean wind's authority (Appendix A, step 1; only ``AdversarialWind`` reads
    # them): tau_mean, which Alg. 1 names apart from the text's tau = L / V, 4 s by default
    # (tau_s); a_max, the limit of its change, 4 m/s^2 (DESIGN 5). Per run:
    # ``TrainConfig.wind_tau_mean_s``, ``wind_a_max_mps2``.
    tau_mean_s: float = 4.0
    a_max_mps2: float = 4.0  # a_max, Appendix A; DESIGN 5: documented choice
    # V_max per stage 0..3, Sec. 3.2; DESIGN 5: documented choice (about 10 m/s in
    # stage 2, 12-14 m/s in stage 3; 0 in stages 0-1, which have no wind, Appendix A).
    v_max_mps: tuple = (0.0, 0.0, 10.0, 13.0)
    slow_scale: float = 2.0  # L_slow = 2.0 L, Sec. 4.1
    fast_scale: float = 0.2  # L_fast = 0.2 L, Sec. 4.1
    dt_s: float = CONTROL_DT_S  # Delta t (constants.py)

    def __post_init__(self):
        if len(self.v_max_mps) != 4 or min(self.v_max_mps) < 0.0:
            raise ValueError(f"v_max_mps = {self.v_max_mps} must hold 4 non-negative speeds "
                             "in m/s, one per curriculum stage 0..3 (Table 1).")
        if not self.tau_mean_s > 0.0:
            raise ValueError(f"tau_mean_s = {self.tau_mean_s} must be positive: it is the mean wind's filter "
                             "time constant in s (Appendix A).")
        if not self.a_max_mps2 > 0.0:
            raise ValueError(f"a_max_mps2 = {self.a_max_mps2} must be positive: it bounds how "
                             "fast the mean wind may change (Appendix A).")
        for name in ("alpha_dryden", "alpha_slow", "alpha_fast"):
            alpha = getattr(self, name)  # dryden_alpha raises for alpha outside (0, 1]
            if not alpha < 1.0:
                raise ValueError(
                    f"{name} = {alpha:.4g}: a Dryden process needs alpha = V dt / L < 1 to keep a "
                    f"memory of its state (DESIGN 5); make its length scale longer "
                    f"than V dt = {self.airspeed_mps * self.dt_s:.4g} m.")

    @property
    def tau_s(self):
        """Sec. 3.2, Step 1: time constant of the mean-wind filter, tau = L / V, in s."""
        return self.length_scale_m / self.airspeed_mps

    @property
    def alpha_dryden(self):
        """Sec. 3.2, Step 2: the adversarial wind's Dryden factor V dt / L."""
        return dryden_alpha(self.airspeed_mps, self.dt_s, self.length_scale_m)

    @property
    def alpha_slow(self):
        """Sec. 4.1: Dryden factor of the DR wind's slow rolling thermals, L_slow = 2 L."""
        return dryden_alpha(self.airspeed_mps, self.dt_s, self.length_scale_m * self.slow_scale)

    @property
    def alpha_fast(self):
        """Sec. 4.1: Dryden factor of the DR wind's fast micro-turbulence, L_fast = 0.2 L."""
        return dryden_alpha(self.airspeed_mps, self.dt_s, self.length_scale_m * self.fast_scale)

    def v_max(self, stage):
        """Sec. 3.2: the wind-speed limit V_max of a curriculum stage (Table 1), in m/s."""
        if not (isinstance(stage, (int, np.integer)) and 0 <= stage < len(self.v_max_mps)):
            raise ValueError(f"Curriculum stage {stage!r} is not one of 0, 1, 2, 3 (Table 1); "
                             "pass the stage index as an int.")
        return float(self.v_max_mps[stage])


def wind_on(stage):
    """Appendix A, first lines: the wind is turned off in stages S <= 1."""
    return stage > 1


def target_wind(action, v_max):
    """Sec. 3.2, "Adversarial Action Space": w_target = V_max tanh(clip(a_adv, -1, 1)).

    action (N, 3) -> target (N, 3) in m/s. Each component lies strictly inside
    (-V_max, V_max), as tanh(1) < 1; the vector's norm is bounded later by clamp_magnitude.
    """
    return v_max * np.tanh(np.clip(action, -1.0, 1.0))


def mean_wind_step(mu, target, dt, tau, a_max):
    """Appendix A, step 1: smoothed mean wind, EMA towards the target with a bounded change.

    mu_target = a_ctrl mu + (1 - a_ctrl) target, a_ctrl = exp(-dt / tau); the change
    mu_target - mu is clamped per axis to +-a_max dt. mu, target (N, 3) in m/s -> (N, 3).
    """
    a_ctrl = np.exp(-dt / tau)
    mu_target = a_ctrl * mu + (1.0 - a_ctrl) * target
    delta = np.clip(mu_target - mu, -a_max * dt, a_max * dt)
    return mu + delta


def dryden_alpha(v, dt, length):
    """Sec. 3.2, Step 2: Dryden spatial-frequency factor alpha_dryden = V dt / L."""
    if not length > 0.0:
        raise ValueError(f"Dryden length scale L = {length} m must be positive.")
    alpha = v * dt / length
    if not 0.0 < alpha <= 1.0:
        raise ValueError(
            f"Dryden factor alpha = V dt / L = {v} * {dt} / {length} = {alpha:.4g} must lie in "
            f"(0, 1]: use a positive airspeed and step, and a length scale L >= V dt.")
    return alpha


def dryden_step(x, noise, sigma, alpha):
    """Appendix A, step 2: Dryden turbulence update x <- (1 - alpha) x + sigma sqrt(2 alpha) n.

    x, noise (N, 3), noise standard normal; sigma a scalar in m/s -> x (N, 3) in m/s.
    """
    if not sigma >= 0.0:
        raise ValueError(f"Turbulence intensity sigma = {sigma} m/s must be a non-negative number.")
    return (1.0 - alpha) * x + sigma * np.sqrt(2.0 * alpha) * noise


def dryden_stationary_variance(sigma, alpha):
    """Sec. 3.2, Step 2: stationary per-axis variance of the Dryden recursion, sigma^2/(1-alpha/2).

    From Var = (1 - alpha)^2 Var + 2 alpha sigma^2 (DESIGN 5): the discrete process
    slightly exceeds sigma^2; its lag-k autocorrelation is (1 - alpha)^k.
    """
    return sigma**2 / (1.0 - alpha / 2.0)


def dr_component_sigma(sigma):
    """Sec. 4.1: intensity of each of the two DR processes, sigma / sqrt(2).

    "Total aerodynamic variance distributed to maintain a balanced RMS energy": the two
    halves of the variance sum to about sigma^2 (DESIGN 5).
    """
    return sigma / np.sqrt(2.0)


def dr_stationary_variance(sigma, alpha_slow, alpha_fast):
    """Sec. 4.1: stationary per-axis variance of the DR wind, the sum of its two processes."""
    s = dr_component_sigma(sigma)
    return dryden_stationary_variance(s, alpha_slow) + dryden_stationary_variance(s, alpha_fast)


def magnitude(v):
    """Sec. 3.2: magnitude |v| of each row, (N, 3) -> (N, 1)."""
    # Implementation detail: hypot instead of sqrt(sum(v^2)), so that tiny or huge speeds
    # neither underflow to 0 nor overflow to inf when squared.
    return np.hypot.reduce(v, axis=-1, keepdims=True)


def clamp_magnitude(v, v_max):
    """Sec. 3.2, end of "Dryden turbulence filter": clamp each wind vector to |v| <= V_max.

    Rows longer than V_max are scaled down to V_max along their direction; the others are
    returned bit for bit. v (N, 3) in m/s -> (N, 3); V_max = 0 gives zeros.
    """
    if not v_max >= 0.0:
        raise ValueError(f"V_max = {v_max} m/s must be a non-negative speed.")
    norm = magnitude(v)  # (N, 1)
    scale = np.divide(v_max, norm, out=np.ones_like(norm), where=norm > v_max)  # (N, 1)
    return v * scale


def drag_force(v_wind, v_body, cda, rho=AIR_DENSITY_KGPM3):
    """DESIGN 5 (wind -> force, Sec. 3.2): quadratic drag F = 0.5 rho CdA |v_r| v_r.

    v_r = v_wind - v_body is the air's velocity relative to the body. v_wind, v_body (N, 3)
    in m/s, cda in m^2, rho in kg/m^3 -> F (N, 3) in N.
    """
    v_rel = v_wind - v_body  # (N, 3)
    return 0.5 * rho * cda * magnitude(v_rel) * v_rel


WIND = WindConstants()  # the kit's constants; defined here, after dryden_alpha, which they call


def _zero_state(num_envs):
    """An (N, 3) zero wind state, after checking N."""
    if not (isinstance(num_envs, (int, np.integer)) and num_envs >= 1):
        raise ValueError(f"num_envs = {num_envs!r} must be a positive int (the batch size N).")
    return np.zeros((num_envs, 3))


class AdversarialWind:
    """The wind of HARL-AC (Sec. 3.2, Appendix A): the adversary's mean wind plus turbulence.

    State per environment: mean wind `mu` and Dryden turbulence `x_turb`, both (N, 3) m/s, and
    the wind agent's held action. Implementation detail (the paper leaves the adversary's
    decision rate open): the agent decides at each episode's first step and every
    ``decision_steps`` control steps after; between decisions the model holds its last action
    (1: a new action every step).
    """

    def __init__(self, num_envs, constants=WIND, decision_steps=1):
        if not (isinstance(decision_steps, (int, np.integer)) and decision_steps >= 1):
            raise ValueError(f"decision_steps = {decision_steps!r} must be a positive int.")
        self.constants = constants
        self.num_envs = num_envs
        self.decision_steps = int(decision_steps)
        self.mu = _zero_state(num_envs)  # (N, 3)
        self.x_turb = _zero_state(num_envs)  # (N, 3)
        self.held = _zero_state(num_envs)  # (N, 3) the action in force
        self.since = np.zeros(num_envs, dtype=int)  # steps since the episode began

    def decides(self):
        """(N,) bool: whether the next step takes a new wind action (else it holds ``held``)."""
        return self.since % self.decision_steps == 0

    @property
    def mean_wind(self):
        """The current mean wind mu (N, 3), a copy: the wind agent observes it (Sec. 3.1)."""
        return self.mu.copy()

    def reset(self, env_ids):
        """Zero the state of the environments env_ids (int indices or an (N,) bool mask)."""
        self.mu[env_ids] = 0.0
        self.x_turb[env_ids] = 0.0
        self.held[env_ids] = 0.0
        self.since[env_ids] = 0

    def step(self, action, sigma, stage, rng):
        """Appendix A: one wind step; action (N, 3), sigma in m/s -> wind velocity v (N, 3) m/s.
        Where the agent does not decide (``decides``), the held action replaces ``action``.

        Alg. 1 as printed computes v_raw = mu + x_turb in Step 3 and returns v_wind, which it
        never defines: it leaves out the clamp between them. The kit applies Sec. 3.2's
        |v| <= V_max (``clamp_magnitude``), which the text says comes before the wind is
        applied as a force, so the returned wind is the clamped one."""
        c = self.constants
        v_max = c.v_max(stage)
        action = np.asarray(action, dtype=float)
        if action.shape != (self.num_envs, 3) or not np.all(np.isfinite(action)):
            raise ValueError(f"The wind action must be a finite array of shape "
                             f"({self.num_envs}, 3), one 3-D action per environment; "
                             f"got shape {action.shape}.")
        if not wind_on(stage):
            self.reset(slice(None))
            return np.zeros((self.num_envs, 3))
        action = np.where(self.decides()[:, None], action, self.held)
        self.held, self.since = action, self.since + 1
        target = target_wind(action, v_max)
        self.mu = mean_wind_step(self.mu, target, c.dt_s, c.tau_mean_s, c.a_max_mps2)
        noise = rng.standard_normal((self.num_envs, 3))
        self.x_turb = dryden_step(self.x_turb, noise, sigma, c.alpha_dryden)
        return clamp_magnitude(self.mu + self.x_turb, v_max)


class StochasticWind:
    """The DR baseline's and the evaluation's wind (Sec. 4.1): no adversary; the sum of slow
    rolling thermals `x_slow` (L_slow = 2 L) and fast micro-turbulence `x_fast` (L_fast = 0.2 L),
    two independent Dryden processes of intensity sigma / sqrt(2) each, (N, 3) m/s.
    """

    def __init__(self, num_envs, constants=WIND):
        self.constants = constants
        self.num_envs = num_envs
        self.x_slow = _zero_state(num_envs)  # (N, 3)
        self.x_fast = _zero_state(num_envs)  # (N, 3)

    @property
    def mean_wind(self):
        """The slow process x_slow (N, 3), a copy, in place of a mean wind."""
        # Implementation detail: the DR wind has no adversarial mean; its slow rolling
        # component plays that role in the wind agent's observation (Sec. 3.1, 19-D obs).
        return self.x_slow.copy()

    def reset(self, env_ids):
        """Zero the state of the environments env_ids (int indices or an (N,) bool mask)."""
        self.x_slow[env_ids] = 0.0
        self.x_fast[env_ids] = 0.0

    def step(self, sigma, stage, rng):
        """Sec. 4.1: one DR wind step; sigma in m/s -> wind velocity v (N, 3) in m/s."""
        c = self.constants
        v_max = c.v_max(stage)
        if not wind_on(stage):
            self.reset(slice(None))
            return np.zeros((self.num_envs, 3))
        s = dr_component_sigma(sigma)
        noise_slow = rng.standard_normal((self.num_envs, 3))
        noise_fast = rng.standard_normal((self.num_envs, 3))
        self.x_slow = dryden_step(self.x_slow, noise_slow, s, c.alpha_slow)
        self.x_fast = dryden_step(self.x_fast, noise_fast, s, c.alpha_fast)
        return clamp_magnitude(self.x_slow + self.x_fast, v_max)

