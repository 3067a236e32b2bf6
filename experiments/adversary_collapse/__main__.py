"""Which wind learner keeps attacking Team A, where the kit's collapses to one constant corner?

Run from the repo root: ``python -m experiments.adversary_collapse [--start RUN] --variants kit beta
[--steps 8000000]``. ``RUN`` is a default run stopped just after it entered stage 2 (its
checkpoint.pt holds the optimisers' state; the committed one, ``stage2-start/`` in the data
folder, is ``python harlac.py train --update-threads 1`` seed 0 stopped by Ctrl-C at its entry
to stage 2, 4.46 M steps). Team B has not learned
before stage 2 in any variant, so every variant starts from the same Team A, curriculum and
counters, with a fresh wind agent of its own kind, and trains until 2 M steps past its entry to
stage 3, or ``--steps`` at most, into
``results/experiments/adversary-collapse/<variant>-seed<k>/``, a run folder like any other
(its progress.csv holds the wind's diagnostics, ``adversary.py``). Then the wind of its last
checkpoint is attacked at sigma 7 (the zero action, the 8 corners, its own wind; 512 episodes
each, ``attack.py``) into that folder's attack.csv, and ``summary.csv`` beside the folders
gets a line per variant's folder:

| variant  | the wind agent                                                          |
|----------|-------------------------------------------------------------------------|
| ``kit``  | the default: a Gaussian with a tanh-bounded mean, its draws clipped to the box |
| ``beta`` | ``--wind-happo distribution=beta``: a Beta distribution per axis inside the box |
| ``beta-entropy`` | the Beta with ten times the entropy bonus (``entropy_coef=0.06``)  |
| ``population`` | ``--wind-happo members=3``: 3 of the default wind agents, env i played by member i % 3 |
| ``mean-penalty`` | ``--wind-happo mean_penalty=1``: the default, with a penalty on the mean's pre-activation beyond +-2 |
"""

import dataclasses
import os
import shutil

import numpy as np

import adversary
import attack
import runs
from config import train_config_from_json
from experiments import data_dir, parser
from train import Trainer, train

VARIANTS = {"kit": {}, "beta": {"wind_happo": {"distribution": "beta"}},
            "beta-entropy": {"wind_happo": {"distribution": "beta", "entropy_coef": 0.06}},
            "population": {"wind_happo": {"members": 3}},
            "mean-penalty": {"wind_happo": {"mean_penalty": 1.0}}}
RUN_FILES = ("progress.csv", "transitions.csv", "exposure.csv")
SIGMA, EPISODES = 7.0, 512
START = os.path.join("results", "experiments", "adversary-collapse", "stage2-start")  # committed
STAGE3_STEPS = 2_000_000  # a variant that reaches stage 3 trains this far into it
SUMMARY_KEYS = ("variant", "seed", "env_step", "stage", "stage3_step", "success", "wind_saturated", "wind_spread",
                "wind_clipped", "wind_target_mps", "zero", "learned", "worst_corner", "worst_corner_name")


def start_variant(start, variant, out, steps):
    """A run folder in ``out`` that resumes ``start``'s checkpoint with ``variant``'s settings and
    a fresh wind agent of its kind, to train ``steps`` further; returns its TrainConfig."""
    state = runs.load_checkpoint(os.path.join(start, "checkpoint.pt"))
    if state["stage"] != 2 or runs.POLICY_ONLY in state:
        raise SystemExit(f"{start}/checkpoint.pt must be a stage-2 checkpoint with the optimisers' state "
                         f"(stage {state['stage']}, policy only: {runs.POLICY_ONLY in state})")
    base = runs.read_config_dict(start)
    cfg = train_config_from_json({**base, **VARIANTS[variant], "out": out,
                                  "total_steps": int(state["env_step"]) + steps})
    os.makedirs(out, exist_ok=True)
    for name in RUN_FILES:
        shutil.copy(os.path.join(start, name), os.path.join(out, name))
    fresh = Trainer(dataclasses.replace(cfg, out=out))
    state["teams"]["B"] = fresh.teams["B"].state_dict()  # Team B of the variant's kind, untrained
    fresh.env.close()
    runs.save_checkpoint(state, os.path.join(out, "checkpoint.pt"))
    runs.write_config(cfg)
    return cfg


def far_enough(trainer):
    """A variant's end: STAGE3_STEPS past its last entry to stage 3."""
    entry = stage3_entry(trainer.cfg.out)
    return trainer.stage == 3 and entry is not None and trainer.env_step >= entry + STAGE3_STEPS


def stage3_entry(run):
    """The env step at which the run entered stage 3 for the last time (None if it did not)."""
    entries = [int(r["env_step"]) for r in runs.read_csv(os.path.join(run, "transitions.csv")) if r["to_stage"] == "3"]
    return entries[-1] if entries else None


def summary_row(run):
    """One line of what a variant's run and the attack of its last checkpoint measured: where it
    got, the wind's diagnostics over its last 25 iterations, and Team A's success against the
    zero action, its own wind and the worst corner at sigma 7."""
    cfg = runs.read_config(run)
    last = runs.read_csv(os.path.join(run, "progress.csv"))[-1]
    late = [r for r in runs.read_csv(os.path.join(run, "progress.csv")) if r.get("wind_saturated")][-25:]
    mean = {k: float(np.mean([float(r[k]) for r in late])) for k in adversary.DIAGNOSTIC_KEYS}
    attacked = [r for r in runs.read_csv(os.path.join(run, "attack.csv")) if r["checkpoint_step"] == last["env_step"]
                and float(r["sigma"]) == SIGMA]
    by_wind = {r["wind"]: r for r in attacked}
    worst = by_wind.get(attack.WORST_CORNER, {})
    return {"variant": os.path.basename(run).rsplit("-seed", 1)[0], "seed": cfg.seed, "env_step": last["env_step"],
            "stage": last["stage"], "stage3_step": stage3_entry(run) or "", "success": last["success"], **mean,
            "zero": by_wind.get("zero", {}).get("success", ""), "learned": by_wind.get("learned", {}).get("success", ""),
            "worst_corner": worst.get("success", ""), "worst_corner_name": worst.get("corner", "")}


def plot(folder, out=os.path.join("figures", "adversary_collapse.png")):
    """The variants' diagnostics against env steps, one line each, from their progress.csv,
    a tick at each one's entry to stage 3: ``figures/adversary_collapse.png``."""
    from figures.adversary import PANELS, diagnostic_series
    from figures.common import plt, save

    names = sorted(n for n in os.listdir(folder) if os.path.exists(os.path.join(folder, n, "attack.csv")))
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    for ax, (key, title) in zip(axes.ravel(), PANELS.items()):
        for i, name in enumerate(names):
            run = os.path.join(folder, name)
            steps, values = diagnostic_series(run)
            line, = ax.plot(steps / 1e6, values[key], lw=1, label=name.rsplit("-seed", 1)[0], color=f"C{i}")
            entry = stage3_entry(run)
            if entry is not None:
                ax.axvline(entry / 1e6, color=line.get_color(), lw=0.6, ls=":")
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("env steps (M); dotted: the variant's entry to stage 3")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("the wind agent from one stage-2 start, per variant (python -m experiments.adversary_collapse)",
                 fontsize=10)
    fig.tight_layout()
    return save(fig, os.path.dirname(out), os.path.basename(out))


def main():
    cli = parser(__spec__.name, __doc__)
    cli.add_argument("--start", default=START, help=f"run folder stopped just after entering stage 2 (default {START})")
    cli.add_argument("--plot-only", action="store_true", help="only redraw figures/adversary_collapse.png")
    cli.add_argument("--variants", nargs="+", choices=list(VARIANTS), default=list(VARIANTS))
    cli.add_argument("--steps", type=int, default=8_000_000, help="env steps at most to train each variant from the "
                     f"start (it ends {STAGE3_STEPS:,} steps into stage 3)")
    cli.add_argument("--no-progress", action="store_true", help="no progress bars")
    args = cli.parse_args()
    folder = data_dir("adversary-collapse")
    if args.plot_only:
        print(plot(folder))
        return 0
    for variant in args.variants:
        out = os.path.join(folder, f"{variant}-seed{runs.read_config(args.start).seed}")
        if os.path.exists(os.path.join(out, "config.json")):
            cfg = runs.read_config(out)  # a variant started before: continue it
        else:
            cfg = start_variant(args.start, variant, out, args.steps)
        trainer = train(cfg, resume=True, progress=not args.no_progress, stop_when=far_enough)
        if trainer.stopped and not far_enough(trainer):
            return 130
        winds = ("zero", *adversary.CORNERS, "learned")
        _, stopped = attack.attack(out, sigma=SIGMA, episodes=EPISODES, winds=winds, progress=not args.no_progress)
        if stopped:
            return 130
    rows = [summary_row(os.path.join(folder, name)) for name in sorted(os.listdir(folder))
            if os.path.exists(os.path.join(folder, name, "attack.csv"))]
    runs.write_csv(os.path.join(folder, "summary.csv"), SUMMARY_KEYS, rows)
    print(plot(folder))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
