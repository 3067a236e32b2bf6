"""Sec. 5.1, the paper's open question: which part of the state space did Team A see?

The paper hypothesises that the adversary "exposes the cooperative agents to a larger portion
of the search space" than DR, and says that recordings "of the state-ranges and wind force
characteristics exposed to the cooperative team" are needed to confirm it. This module keeps
those recordings: per group (a training stage, or an evaluation sea state) a histogram of
each quantity below, over every env and control step, written to the run folder as CSV
(``exposure.csv`` from training, ``eval_exposure.csv`` from evaluation).

| quantity                 | meaning                                                    | units |
|--------------------------|------------------------------------------------------------|-------|
| ``wind_speed_mps``       | \\|v_w\\|, the wind velocity acting on the drone             | m/s   |
| ``wind_force_n``         | \\|F_wind\\|, the drag force it exerts on the drone          | N     |
| ``wind_turn_rate_radps`` | angle between the wind vectors ``TURN_WINDOW_STEPS`` apart, over that time: how fast the wind changes direction | rad/s |
| ``distance_m``           | capture point to goal                                      | m     |
| ``tilt_rad``             | angle between the drone's body z axis and world up         | rad   |

The turn rate is taken over 0.5 s rather than one control step: step to step, the Dryden
recursions' white-noise kicks turn the wind by about 0.2 rad (10 rad/s at 50 Hz) whatever
the gusts do, which would hide the direction changes a drone has to fly against. Only
steps at least that far into an episode, with wind at both ends, count. Values beyond a
histogram's range are counted in its last bin, so no step is lost.
"""

import csv
import os

import numpy as np

EXPOSURE_BINS = {  # quantity -> (low, high, number of bins)
    "wind_speed_mps": (0.0, 20.0, 40),
    "wind_force_n": (0.0, 20.0, 40),
    "wind_turn_rate_radps": (0.0, 2 * float(np.pi), 40),  # pi / 0.5 s is the largest
    "distance_m": (0.0, 4.0, 40),
    "tilt_rad": (0.0, float(np.pi), 36),
}
EXPOSURE_KEYS = ("group", "quantity", "bin_low", "bin_high", "count")
TURN_WINDOW_STEPS = 25  # 0.5 s at 50 Hz
CALM_MPS = 1e-6  # below this the wind has no direction


def bin_counts(x, low, high, bins):
    """Histogram of x on ``bins`` equal bins of [low, high); outside values go to the end bins."""
    idx = np.clip(np.floor((np.asarray(x, dtype=float) - low) / (high - low) * bins), 0, bins - 1)
    return np.bincount(idx.astype(int), minlength=bins)


def wind_turn_rate(earlier_wind, wind, dt):
    """Direction change rate (rad/s) of the wind between two times dt apart, NaN where calm."""
    prev_speed, speed = np.linalg.norm(earlier_wind, axis=-1), np.linalg.norm(wind, axis=-1)
    calm = (prev_speed < CALM_MPS) | (speed < CALM_MPS)
    cos = np.sum(earlier_wind * wind, axis=-1) / np.where(calm, 1.0, prev_speed * speed)
    return np.where(calm, np.nan, np.arccos(np.clip(cos, -1.0, 1.0)) / dt)


class Exposure:
    """Histograms of the quantities above per group, fed one control step at a time."""

    def __init__(self, dt, window=TURN_WINDOW_STEPS):
        self.dt, self.window = dt, window
        self._counts = {}  # (group, quantity) -> counts (bins,)
        self._pending = {}  # (group, quantity) -> value arrays recorded but not yet binned
        self.history = None  # (window, N, 3): the last ``window`` winds of each env, a ring
        self.age = None  # (N,) steps recorded in each env's current episode

    def new_episodes(self):
        """Every env starts a new episode (a stage change): no turn rate across the reset."""
        self.history, self.age = None, None

    def record(self, group, info, counted=None):
        """Add one step of every env (or of the envs where ``counted``, a (N,) bool mask):
        ``info`` of ``CatchEnv.step``."""
        wind = info["wind"]
        n = len(wind)
        if self.history is None:
            self.history, self.age = np.zeros((self.window, n, 3)), np.zeros(n, dtype=int)
        slot = self.age % self.window  # where this env's wind of `window` steps ago sits
        earlier = self.history[slot, np.arange(n)]
        turn = wind_turn_rate(earlier, wind, self.window * self.dt)
        turn = np.where(self.age >= self.window, turn, np.nan)
        mask = np.ones(n, dtype=bool) if counted is None else np.asarray(counted, dtype=bool)
        values = {"wind_speed_mps": np.linalg.norm(wind, axis=1),
                  "wind_force_n": np.linalg.norm(info["wind_force"], axis=1),
                  "wind_turn_rate_radps": turn, "distance_m": info["distance"], "tilt_rad": info["tilt_rad"]}
        for quantity, x in values.items():  # binned in bulk by `counts`: this runs every step
            self._pending.setdefault((group, quantity), []).append(x[mask])
        self.history[slot, np.arange(n)] = wind
        ended = info["success"] | info["crash"] | info["timeout"] | info["nonfinite"]
        self.age = np.where(ended, 0, self.age + 1)  # the next step starts a new episode

    @property
    def counts(self):
        """(group, quantity) -> histogram counts (bins,), with every recorded step binned."""
        for key, xs in self._pending.items():
            x = np.concatenate(xs)
            self._counts[key] = self._counts.get(key, 0) + bin_counts(x[np.isfinite(x)], *EXPOSURE_BINS[key[1]])
        self._pending = {}
        return self._counts

    def rows(self):
        out = []
        for (group, quantity), counts in sorted(self.counts.items()):
            low, high, bins = EXPOSURE_BINS[quantity]
            edges = np.linspace(low, high, bins + 1)
            out += [{"group": group, "quantity": quantity, "bin_low": float(edges[i]),
                     "bin_high": float(edges[i + 1]), "count": int(c)} for i, c in enumerate(counts)]
        return out

    def state_dict(self):
        return {"rows": [[g, q, [int(c) for c in v]] for (g, q), v in sorted(self.counts.items())]}

    def load_state_dict(self, state):
        self._counts = {(g, q): np.array(v, dtype=np.int64) for g, q, v in state["rows"]}
        self._pending = {}
        self.new_episodes()

    def write_csv(self, path):
        """Write the histograms atomically (a temporary file, then a rename)."""
        with open(path + ".tmp", "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=EXPOSURE_KEYS)
            writer.writeheader()
            writer.writerows(self.rows())
        os.replace(path + ".tmp", path)


def read_exposure_csv(path):
    """exposure CSV -> {(group, quantity): (bin_low (B,), bin_high (B,), count (B,))}."""
    table = {}
    with open(path) as f:
        for r in csv.DictReader(f):
            table.setdefault((r["group"], r["quantity"]), []).append(
                (float(r["bin_low"]), float(r["bin_high"]), int(r["count"])))
    return {k: tuple(np.array(col) for col in zip(*v)) for k, v in table.items()}


def histogram_quantile(bin_low, bin_high, count, q):
    """The q-quantile of a histogram, linear within the bin it falls in (NaN if empty)."""
    if count.sum() == 0:
        return float("nan")
    cum = np.cumsum(count) / max(count.sum(), 1)
    i = int(np.searchsorted(cum, q))
    i = min(i, len(count) - 1)
    below = cum[i - 1] if i else 0.0
    frac = (q - below) / max(cum[i] - below, 1e-12)
    return float(bin_low[i] + np.clip(frac, 0.0, 1.0) * (bin_high[i] - bin_low[i]))
