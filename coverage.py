"""Sec. 5.1, the paper's open question: which part of the state space did Team A see?

The paper hypothesises that the adversary "exposes the cooperative agents to a larger portion
of the search space" than DR, and says that recordings "of the state-ranges and wind force
characteristics exposed to the cooperative team" are needed to confirm it. This module keeps
those recordings: per group (a training stage, or an evaluation sea state) a histogram of
each quantity below, over every env and control step, written to the run folder as CSV
(``coverage.csv`` from training, ``eval_coverage.csv`` from evaluation).

| quantity               | meaning                                                      | units |
|------------------------|--------------------------------------------------------------|-------|
| ``wind_speed_mps``     | |v_w|, the wind velocity acting on the drone                 | m/s   |
| ``wind_turn_rate_radps`` | angle between consecutive wind vectors / dt (the wind's direction change rate; steps with no wind are left out) | rad/s |
| ``distance_m``         | capture point to goal                                        | m     |
| ``tilt_rad``           | angle between the drone's body z axis and world up           | rad   |

Values beyond a histogram's range are counted in its last bin, so no step is lost.
"""

import csv
import os

import numpy as np

COVERAGE_BINS = {  # quantity -> (low, high, number of bins)
    "wind_speed_mps": (0.0, 20.0, 40),
    "wind_turn_rate_radps": (0.0, 5.0, 50),
    "distance_m": (0.0, 4.0, 40),
    "tilt_rad": (0.0, float(np.pi), 36),
}
COVERAGE_KEYS = ("group", "quantity", "bin_low", "bin_high", "count")
CALM_MPS = 1e-6  # below this the wind has no direction


def bin_counts(x, low, high, bins):
    """Histogram of x on ``bins`` equal bins of [low, high); outside values go to the end bins."""
    idx = np.clip(np.floor((np.asarray(x, dtype=float) - low) / (high - low) * bins), 0, bins - 1)
    return np.bincount(idx.astype(int), minlength=bins)


def wind_turn_rate(prev_wind, wind, dt):
    """Direction change rate of the wind (rad/s) between two steps, NaN where either is calm."""
    prev_speed, speed = np.linalg.norm(prev_wind, axis=-1), np.linalg.norm(wind, axis=-1)
    calm = (prev_speed < CALM_MPS) | (speed < CALM_MPS)
    cos = np.sum(prev_wind * wind, axis=-1) / np.where(calm, 1.0, prev_speed * speed)
    return np.where(calm, np.nan, np.arccos(np.clip(cos, -1.0, 1.0)) / dt)


class Coverage:
    """Histograms of the quantities above per group, fed one control step at a time."""

    def __init__(self, dt):
        self.dt = dt
        self.counts = {}  # (group, quantity) -> counts (bins,)
        self.prev_wind = None  # (N, 3) wind of the previous step, where the episode goes on

    def new_episodes(self):
        """Every env starts a new episode (a stage change): no turn rate across the reset."""
        self.prev_wind = None

    def record(self, group, info):
        """Add one step of every env: ``info`` of ``CatchEnv.step``."""
        wind = info["wind"]
        values = {"wind_speed_mps": np.linalg.norm(wind, axis=1), "distance_m": info["distance"],
                  "tilt_rad": info["tilt_rad"]}
        if self.prev_wind is not None:
            turn = wind_turn_rate(self.prev_wind, wind, self.dt)
            values["wind_turn_rate_radps"] = turn[np.isfinite(turn)]
        for quantity, x in values.items():
            key = (group, quantity)
            counts = bin_counts(x, *COVERAGE_BINS[quantity])
            self.counts[key] = self.counts.get(key, 0) + counts
        ended = info["success"] | info["crash"] | info["timeout"] | info["nonfinite"]
        self.prev_wind = np.where(ended[:, None], np.nan, wind)  # NaN: the next step is a reset

    def rows(self):
        out = []
        for (group, quantity), counts in sorted(self.counts.items()):
            low, high, bins = COVERAGE_BINS[quantity]
            edges = np.linspace(low, high, bins + 1)
            out += [{"group": group, "quantity": quantity, "bin_low": float(edges[i]),
                     "bin_high": float(edges[i + 1]), "count": int(c)} for i, c in enumerate(counts)]
        return out

    def state_dict(self):
        return {"rows": [[g, q, [int(c) for c in v]] for (g, q), v in sorted(self.counts.items())]}

    def load_state_dict(self, state):
        self.counts = {(g, q): np.array(v, dtype=np.int64) for g, q, v in state["rows"]}
        self.prev_wind = None

    def write_csv(self, path):
        """Write the histograms atomically (a temporary file, then a rename)."""
        with open(path + ".tmp", "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=COVERAGE_KEYS)
            writer.writeheader()
            writer.writerows(self.rows())
        os.replace(path + ".tmp", path)


def read_coverage_csv(path):
    """coverage CSV -> {(group, quantity): (bin_low (B,), bin_high (B,), count (B,))}."""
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
