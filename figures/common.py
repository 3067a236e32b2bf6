"""What every figure module shares: the methods' labels and colours, saving a figure, and the
error a figure raises when a CSV it needs is missing."""

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from runs import read_csv  # noqa: E402

LABELS = {"harl-ac": "HARL-AC (adversarial)", "dr": "DR (stochastic)", "baseline-ss4": "Baseline SS4",
          # the 2 x 2 ablation's other cells (task.ABLATION_CELLS)
          "harl-ac-fixed-sigma": "learned wind, fixed sigma", "dr-bidirectional-sigma": "DR wind, bidirectional sigma"}
COLORS = {"harl-ac": "tab:red", "dr": "tab:blue", "baseline-ss4": "tab:gray", "harl-ac-fixed-sigma": "tab:orange",
          "dr-bidirectional-sigma": "tab:cyan"}
DPI = 80


class MissingResults(Exception):
    """A CSV a figure needs is not there; the message says which command writes it."""


def read_needed_csv(path, how):
    """Rows of a CSV a figure needs; ``how`` says how the file is made, for the error."""
    if not os.path.exists(path):
        raise MissingResults(f"{path} is missing: {how}.")
    return read_csv(path)


def save(fig, out, name):
    """Write a figure as ``out/name`` (making ``out``), close it; returns the path."""
    os.makedirs(out, exist_ok=True)
    path = os.path.join(out, name)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def made_by_train(run):
    return f"it is written by `python harlac.py train --out {run}` (is {run} a run folder?)"


def made_by_eval(run):
    return f"run `python harlac.py eval {run}`"
