"""Plot the learning curves of training runs from their progress.csv and transitions.csv.

``python figures/plot_progress.py RUN_DIR [RUN_DIR ...] [--labels A B ...] --out figures/training.png``

Four panels over env steps: success / crash / timeout rates of the last 512 episodes (one
line style per run), the curriculum stage with the stage EMA r_bar and sigma, Team A's
largest mean reward terms per step, and the agents' policy entropies. Vertical lines mark
each run's stage transitions. A single-seed view; the paper's mean-and-CI figure (Fig. 2)
needs several seeds.
"""

import argparse
import csv
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TERMS = ("distance_to_goal", "proximity_bonus", "smooth_landing", "magnet_reward", "crash_penalty",
         "orientation", "zero_sum", "wind_distance")
STYLES = ("-", "--", ":", "-.")


def read_rows(path):
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return list(csv.DictReader(f))


def number(x):
    return float(x) if x not in ("", None) else float("nan")


def plot(run_dirs, out, labels=None):
    """The figure; ``labels`` name the runs in the legends (default: their folder names)."""
    if labels is not None and len(labels) != len(run_dirs):
        raise SystemExit(f"--labels gives {len(labels)} names for {len(run_dirs)} runs: give one per run.")
    fig, axes = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    for k, run in enumerate(run_dirs):
        rows = read_rows(os.path.join(run, "progress.csv"))
        if not rows:
            raise SystemExit(f"{run}: no progress.csv; is it a run folder of `harlac.py train`?")
        name = labels[k] if labels else os.path.basename(os.path.normpath(run))
        ls = STYLES[k % len(STYLES)]
        x = [int(r["env_step"]) / 1e6 for r in rows]
        for key, color in (("success", "tab:green"), ("crash", "tab:red"), ("timeout", "tab:orange")):
            axes[0].plot(x, [number(r[key]) for r in rows], ls, color=color, label=f"{name} {key}")
        axes[1].plot(x, [number(r["stage"]) for r in rows], ls, color="k", label=f"{name} stage")
        axes[1].plot(x, [number(r["sigma"]) for r in rows], ls, color="tab:blue", label=f"{name} sigma")
        axes[1].plot(x, [3 * number(r["r_bar"]) for r in rows], ls, color="tab:purple", label=f"{name} 3 r_bar")
        for term in TERMS:
            axes[2].plot(x, [number(r[f"r_{term}"]) for r in rows], ls, label=f"{name} {term}")
        for agent in ("drone", "arm", "wind"):
            axes[3].plot(x, [number(r[f"{agent}_entropy"]) for r in rows], ls, label=f"{name} {agent}")
        for t in read_rows(os.path.join(run, "transitions.csv")):
            for ax in axes:
                ax.axvline(int(t["env_step"]) / 1e6, ls=ls, color="grey", lw=0.8)
    axes[0].set_ylabel("rate, last 512 episodes")
    axes[1].set_ylabel("stage, sigma (m/s), 3 r_bar")
    axes[2].set_ylabel("mean term per step")
    axes[3].set_ylabel("policy entropy")
    axes[3].set_xlabel("env steps (millions)")
    for ax in axes:
        ax.legend(fontsize=7, ncol=3, loc="best")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    os.makedirs(os.path.dirname(out) or ".", exist_ok=True)
    fig.savefig(out, dpi=80)
    print(f"wrote {out}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="run folders")
    parser.add_argument("--labels", nargs="+", default=None,
                        help="a name per run for the legends (default: the folder names)")
    parser.add_argument("--out", default="figures/training.png", help="PNG to write")
    args = parser.parse_args()
    plot(args.runs, args.out, args.labels)


if __name__ == "__main__":
    main()
