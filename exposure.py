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
    """Histograms of the quantities above per group, fed one control step at a time.

    ``record`` only keeps a step's arrays; every ``FLUSH_STEPS`` steps (and before the counts
    are read or the episodes restart) the kept steps are turned into values at once, stacked
    (S, N, ...), which costs a rollout a few numpy calls instead of a dozen per step.
    """

    FLUSH_STEPS = 128  # one default rollout

    def __init__(self, dt, window=TURN_WINDOW_STEPS):
        self.dt, self.window = dt, window
        self._counts = {}  # (group, quantity) -> counts (bins,)
        self._pending = {}  # (group, quantity) -> value arrays recorded but not yet binned
        self._steps = []  # (group, info arrays, counted) of the steps not yet turned into values
        self.history = None  # (window, N, 3): each env's winds of the last ``window`` steps, oldest first
        self.age = None  # (N,) steps recorded in each env's current episode

    def new_episodes(self):
        """Every env starts a new episode (a stage change): no turn rate across the reset."""
        self._flush()
        self.history, self.age = None, None

    def record(self, group, info, counted=None):
        """Add one step of every env (or of the envs where ``counted``, a (N,) bool mask):
        ``info`` of ``CatchEnv.step``."""
        ended = info["success"] | info["crash"] | info["timeout"] | info["nonfinite"]
        n = len(ended)
        mask = np.ones(n, dtype=bool) if counted is None else np.asarray(counted, dtype=bool)
        self._steps.append((group, info["wind"], info["wind_force"], info["distance"],
                            info["tilt_rad"], ended, mask))
        if len(self._steps) >= self.FLUSH_STEPS:
            self._flush()

    def _flush(self):
        """Turn the kept steps into values: (S, N) arrays, the turn rate against each env's
        wind ``window`` steps before, where its episode is at least that old."""
        if not self._steps:
            return
        groups, wind, force, distance, tilt, ended, mask = zip(*self._steps)
        self._steps = []
        wind, ended = np.stack(wind), np.stack(ended)  # (S, N, 3), (S, N)
        S, n = ended.shape
        if self.history is None:
            self.history, self.age = np.zeros((self.window, n, 3)), np.zeros(n, dtype=int)
        ages = np.empty((S, n), dtype=int)  # each step's age before it, as the episodes run on
        for s in range(S):
            ages[s] = self.age
            self.age = np.where(ended[s], 0, self.age + 1)  # the next step starts a new episode
        winds = np.concatenate([self.history, wind])  # winds[s] is the wind `window` steps before step s
        turn = wind_turn_rate(winds[:S], wind, self.window * self.dt)
        self.history = winds[-self.window:]
        values = {"wind_speed_mps": np.linalg.norm(wind, axis=-1),
                  "wind_force_n": np.linalg.norm(np.stack(force), axis=-1),
                  "wind_turn_rate_radps": np.where(ages >= self.window, turn, np.nan),
                  "distance_m": np.stack(distance), "tilt_rad": np.stack(tilt)}
        mask = np.stack(mask)
        for group in dict.fromkeys(groups):  # binned in bulk by `counts`
            counted = mask & np.array([g == group for g in groups])[:, None]
            for quantity, x in values.items():
                self._pending.setdefault((group, quantity), []).append(x[counted])

    @property
    def counts(self):
        """(group, quantity) -> histogram counts (bins,), with every recorded step binned."""
        self._flush()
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
        self._pending, self._steps = {}, []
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
