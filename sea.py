"""Sec. 3.2, "Wind-Wave Coupling": the sea-state filter and the moving ship deck.

The wind speed drives a slow filter on the sea state U; U sets a Pierson-Moskowitz spectrum,
sampled at 8 frequencies; the spectral amplitudes become a sum of sines with random
per-environment phases in 5 degrees of freedom of the deck, which carries the arm's base.
Everything is batched over N environments.

| paper symbol        | code name                           | units                 |
|---------------------|-------------------------------------|-----------------------|
| U_t                 | ``u``                               | m/s                   |
| ||w_t||             | ``wind_speed``                      | m/s                   |
| tau_sea, alpha_sea  | ``TAU_SEA_S``, ``a``                | s, -                  |
| S(omega)            | ``pierson_moskowitz``               | m^2 s                 |
| alpha_PM, beta_PM   | ``ALPHA_PM``, ``BETA_PM``           | -                     |
| g                   | ``constants.GRAVITY_MPS2``                | m/s^2                 |
| omega_i, Delta omega| ``FREQUENCIES``, ``D_OMEGA``        | rad/s                 |
| A_i                 | ``wave_amplitudes``                 | m                     |
| k_i                 | ``WAVE_NUMBERS``                    | rad/m                 |
| c, c_rot            | ``TRANSLATION_GAINS``, ``ROTATION_GAINS`` | -               |
| phi_i^x             | ``phases`` (N, 5, 8)                | rad                   |
| delta x(t)          | ``platform_motion``                 | m (surge, sway, heave), rad (roll, pitch) |
"""

import numpy as np

from constants import CONTROL_DT_S, GRAVITY_MPS2
from curriculum import get_stage

ALPHA_PM = 0.0081  # Sec. 3.2: alpha_PM
BETA_PM = 0.74  # Sec. 3.2: beta_PM
TAU_SEA_S = 0.5  # Sec. 3.2: tau_sea of the sea-state filter
FREQUENCIES = np.linspace(0.4, 3.0, 8)  # Sec. 3.2: 8 components on [0.4, 3.0] rad/s
D_OMEGA = FREQUENCIES[1] - FREQUENCIES[0]  # Sec. 3.2: Delta omega = 2.6 / 7 rad/s
WAVE_NUMBERS = FREQUENCIES ** 2 / GRAVITY_MPS2  # Sec. 3.2: k_i = omega_i^2 / g (deep water)
TRANSLATION_GAINS = (0.2, 0.1, 1.0)  # Sec. 3.2: c for (surge, sway, heave)
ROTATION_GAINS = (0.5, 1.0)  # Sec. 3.2: c_rot for (roll, pitch)
DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch")
# Sec. 3.2: per-DOF, per-component response coefficient, (5, 8): c_d for the translations,
# c_rot_j k_i for the rotations ("rotational amplitudes additionally scaled by wave number").
DOF_COEFFS = np.vstack([np.outer(TRANSLATION_GAINS, np.ones_like(FREQUENCIES)),
                        np.outer(ROTATION_GAINS, WAVE_NUMBERS)])


def sea_state_step(u, wind_speed, dt, tau_sea=TAU_SEA_S):
    """Sec. 3.2, Wind-Wave Coupling: sea-state filter U <- a U + (1 - a) |w|, a = exp(-dt / tau_sea).

    u, wind_speed: (N,) in m/s; dt, tau_sea in s. Returns the new U, (N,).
    """
    a = np.exp(-dt / tau_sea)
    return a * np.asarray(u, dtype=float) + (1.0 - a) * np.abs(wind_speed)


def pierson_moskowitz(omega, u):
    """Sec. 3.2, Wind-Wave Coupling: Pierson-Moskowitz spectrum S(omega) for sea state U.

    S = ALPHA_PM g^2 / omega^5 exp(-BETA_PM (g / (U omega))^4), in m^2 s, with omega (rad/s) and
    u (m/s) broadcast against each other. S is exactly 0 where U = 0 (its limit), with no warnings.
    """
    omega = np.asarray(omega, dtype=float)
    u = np.asarray(u, dtype=float)
    if np.any(omega <= 0.0) or np.any(u < 0.0):
        raise ValueError("pierson_moskowitz needs omega > 0 rad/s and a sea state U >= 0 m/s "
                         "(U is a filtered wind speed).")
    calm = u == 0.0
    u_safe = np.where(calm, 1.0, u)  # Implementation detail: keeps g / (U omega) finite; masked below
    # A tiny U makes (g / (U omega))^4 overflow to inf, and exp(-inf) = 0 is the right limit.
    with np.errstate(over="ignore", divide="ignore"):
        s = ALPHA_PM * GRAVITY_MPS2 ** 2 / omega ** 5 * np.exp(-BETA_PM * (GRAVITY_MPS2 / (u_safe * omega)) ** 4)
    return np.where(calm, 0.0, s)


def wave_amplitudes(u):
    """Sec. 3.2, Wind-Wave Coupling: spectral amplitudes A_i = sqrt(2 S(omega_i) Delta omega).

    u: (N,) sea state in m/s. Returns (N, 8) amplitudes in m, one per frequency in FREQUENCIES.
    """
    u = np.asarray(u, dtype=float)
    return np.sqrt(2.0 * pierson_moskowitz(FREQUENCIES, u[:, None]) * D_OMEGA)  # (N, 8)


def platform_motion(t, amplitudes, phases, gates):
    """Sec. 3.2, Wind-Wave Coupling: sum-of-sines deck motion delta_d(t) = sum_i c_d A_i sin(omega_i t + phi_{d,i}).

    t: scalar or (N,) time in s; amplitudes: (N, 8) in m; phases: (N, 5, 8) in rad; gates: (5,) or
    (N, 5) of 0/1. Returns (N, 5) offsets [surge m, sway m, heave m, roll rad, pitch rad]; a gated
    DOF is exactly +0.0 (np.where, not a product, so neither -0.0 nor NaN can leak through).
    """
    amplitudes = np.asarray(amplitudes, dtype=float)
    phases = np.asarray(phases, dtype=float)
    n = amplitudes.shape[0]
    if amplitudes.shape != (n, FREQUENCIES.size) or phases.shape != (n, len(DOF_NAMES), FREQUENCIES.size):
        raise ValueError(f"need amplitudes (N, {FREQUENCIES.size}) and phases (N, {len(DOF_NAMES)}, "
                         f"{FREQUENCIES.size}), got {amplitudes.shape} and {phases.shape}.")
    t = np.asarray(t, dtype=float)
    if t.size not in (1, n):
        raise ValueError(f"t must be a scalar or one time per environment ({n},), got shape {t.shape}.")
    gates = np.asarray(gates)
    if gates.shape not in ((len(DOF_NAMES),), (n, len(DOF_NAMES))) or not np.isin(gates, (0, 1)).all():
        raise ValueError(f"gates must be 0/1 of shape ({len(DOF_NAMES)},) or ({n}, {len(DOF_NAMES)}); "
                         "use stage_gates(stage).")
    weights = DOF_COEFFS * amplitudes[:, None, :]  # (N, 5, 8)
    arg = FREQUENCIES * t.reshape(-1, 1, 1) + phases  # (N, 5, 8)
    on = gates.reshape(-1, len(DOF_NAMES)) != 0  # (N or 1, 5)
    # Implementation detail: the paper's gate "to zero" is applied with np.where, since
    # gate * sum would give -0.0 for a negative sum and NaN for a NaN one.
    return np.where(on, np.sum(weights * np.sin(arg), axis=-1), 0.0)  # (N, 5)


def stage_gates(stage):
    """Table 1 and Sec. 3.2: which DOFs of the deck move in ``stage``; (5,) of 0/1.

    Table 1 has ocean effects only in stage 3, and its caption counts all five DOFs (and a yaw
    the model does not have) as ocean effects, while Sec. 3.2 names only heave and pitch as
    gated to zero early. We follow Table 1 (and DESIGN 6): all five DOFs are gated off in
    stages 0-2 and on in stage 3. The gate comes from ``STAGES[stage].ocean`` in curriculum.py.
    """
    return np.full(len(DOF_NAMES), 1.0 if get_stage(stage).ocean else 0.0)


class Sea:
    """Sec. 3.2: the state of the sea in N environments: the filtered sea state and the phases.

    u: (N,) sea state U in m/s, 0 at the start. phases: (N, 5, 8) in rad, zeros until reset draws them.
    """

    def __init__(self, num_envs):
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}.")
        self.num_envs = int(num_envs)
        self.u = np.zeros(self.num_envs)
        self.phases = np.zeros((self.num_envs, len(DOF_NAMES), FREQUENCIES.size))

    def reset(self, env_ids, rng):
        """New random phases, uniform in [0, 2 pi), and a calm sea (U = 0) for env_ids.

        env_ids: int indices or a (N,) bool mask; rng: a numpy.random.Generator.
        """
        env_ids = np.asarray(env_ids)
        if env_ids.dtype == bool:
            if env_ids.shape != (self.num_envs,):
                raise ValueError(f"a bool env_ids mask must have shape ({self.num_envs},), got {env_ids.shape}.")
            env_ids = np.flatnonzero(env_ids)
        env_ids = env_ids.astype(int).reshape(-1)
        self.phases[env_ids] = rng.uniform(0.0, 2.0 * np.pi, (env_ids.size, len(DOF_NAMES), FREQUENCIES.size))
        self.u[env_ids] = 0.0

    def step(self, wind_speed, t, stage, dt=CONTROL_DT_S):
        """Advance U by one step of the filter and return the deck's offsets delta x(t), (N, 5).

        wind_speed: (N,) wind speed |w| in m/s (np.linalg.norm of the wind vector); t: scalar or
        (N,) time in s; stage: curriculum stage 0-3. U is filtered in every stage so that it is
        continuous when the ocean switches on; only the returned motion is gated.
        """
        wind_speed = np.asarray(wind_speed, dtype=float)
        if wind_speed.shape != (self.num_envs,):
            raise ValueError(f"wind_speed must have shape ({self.num_envs},), one speed per env; got "
                             f"{wind_speed.shape}. Pass np.linalg.norm(wind, axis=-1) for wind vectors.")
        gates = stage_gates(stage)
        self.u = sea_state_step(self.u, wind_speed, dt)
        amplitudes = wave_amplitudes(self.u)  # (N, 8)
        return platform_motion(t, amplitudes, self.phases, gates)  # (N, 5)
