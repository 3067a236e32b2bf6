"""What stops a fresh wind agent from finding what a one-line scripted wind finds?

Run from the repo root: ``python -m experiments.adversary_learning [--checkpoint PATH]
[--variants kit sigmoid-std ...] [--steps 2000000]``. It plays a frozen Team A (mean actions,
stage 3, the checkpoint's sigma) against the scripted winds of ``attack.py`` (zero, push-away,
push-along-velocity) and against a fresh wind agent of each variant, trained ``--steps``
against it and played at its mean, all on the same seeds and 512 episodes, and writes
``results/experiments/adversary-learning/variants.csv`` (one row per wind) and each variant's
learning curve ``curve-<variant>.csv`` beside it.

The default checkpoint is the stage-3 entry (``checkpoint_stage3_step<n>.pt``, committed) of the
run in ``results/experiments/adversary-learning/default-seed0`` (the default config with time-outs
bootstrapped, ``--no-terminal-time-outs``):
Team A is still weak there (a scripted push takes most of its successes), so a learner that
works has something to find. Every fresh agent learns with today's default time-out rule but
the ``bootstrap`` variant; the variants change only the fresh agent's settings:

| variant        | HAPPOConfig of the fresh wind agent                         |
|----------------|-------------------------------------------------------------|
| ``kit``        | the run's own (std = exp(p), entropy bonus 0.006)           |
| ``sigmoid-std``| ``std_param="sigmoid"``: PKU HARL's bounded std, at most 0.5 |
| ``no-entropy`` | ``entropy_coef=0``: nothing grows the std                   |
| ``bootstrap``  | the kit's, but its clock-reading critic bootstraps time-outs (``terminal_time_outs=False``) |
"""

import glob
import os

import attack
import runs
from experiments import data_dir, parser

RUN = os.path.join("results", "experiments", "adversary-learning", "default-seed0")
VARIANTS = {"kit": {}, "sigmoid-std": {"std_param": "sigmoid"}, "no-entropy": {"entropy_coef": 0.0}, "bootstrap": {}}
KEYS = ("checkpoint", "wind", *attack.ATTACK_KEYS[1:])
EPISODES, NUM_ENVS, SEED = 512, 64, 0


def stage3_entry(run):
    found = sorted(glob.glob(os.path.join(run, "checkpoint_stage3_step*.pt")),
                   key=lambda p: int(p.rsplit("step", 1)[1].split(".")[0]))
    if not found:
        raise SystemExit(f"no checkpoint_stage3_step*.pt in {run}: train it first "
                         f"(python harlac.py train --out {run}) or give --checkpoint")
    return found[0]


def main():
    cli = parser(__spec__.name, __doc__)
    cli.add_argument("--run", default=RUN, help=f"run folder (default {RUN})")
    cli.add_argument("--checkpoint", default=None, help="checkpoint to attack (default: the run's stage-3 entry)")
    cli.add_argument("--variants", nargs="+", choices=list(VARIANTS), default=list(VARIANTS), help="fresh agents")
    cli.add_argument("--steps", type=int, default=2_000_000, help="env steps of each fresh agent")
    cli.add_argument("--out", default=None, help="CSV to write (default results/experiments/adversary-learning/"
                     "variants.csv)")
    args = cli.parse_args()
    ckpt = args.checkpoint or stage3_entry(args.run)
    folder = data_dir("adversary-learning")
    out = args.out or os.path.join(folder, "variants.csv")
    team_a = runs.load_policy(args.run, checkpoint=ckpt)
    sigma = float(runs.load_checkpoint(ckpt)["sigma"])
    playing = {"zero", "push-away", "push-along-velocity"} | {f"fresh {v}" for v in args.variants}
    kept = runs.read_csv(out) if os.path.exists(out) else []  # rows of other variants stay
    rows = [r for r in kept if r["checkpoint"] == ckpt and r["wind"] not in playing]

    def play(name, wind):
        r = attack.play_wind(team_a, wind, sigma, EPISODES, NUM_ENVS, SEED)
        rows.append({"checkpoint": ckpt, "wind": name, "sigma": sigma, **r, "checkpoint_step": team_a.env_step})
        runs.write_csv(out, KEYS, rows)
        print(f"{name:>22}: success {r['success']:.3f} crash {r['crash']:.3f} timeout {r['timeout']:.3f}", flush=True)

    for name, wind in (("zero", attack.zero_wind), ("push-away", attack.push_away),
                       ("push-along-velocity", attack.push_along_velocity)):
        play(name, wind)
    for variant in args.variants:
        actor, _ = attack.train_fresh_wind(args.run, ckpt, sigma, args.steps, NUM_ENVS, SEED,
                                           os.path.join(folder, f"curve-{variant}.csv"), progress=False,
                                           happo_overrides=VARIANTS[variant],
                                           terminal_time_outs=variant != "bootstrap")
        play(f"fresh {variant}", attack.actor_wind(actor))


if __name__ == "__main__":
    main()
