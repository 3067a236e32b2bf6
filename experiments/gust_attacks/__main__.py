"""Every method's final Team A against the same winds under both wind models: the claim's attacks.

Run from the repo root: ``python -m experiments.gust_attacks [--play] [--methods M ...]
[--results DIR]``. A Ctrl-C while playing keeps what was played; the same command goes on.

``reproduce`` attacks a run under its own wind model (``attack_rows.run_authority``): the
kit's (tau_mean 4 s, a_max 4 m/s^2, DESIGN 5) for harl-ac, dr and baseline-ss4, the gusting one
(0.5 s, 16 m/s^2) for the gusting variants. To compare the methods' robustness to gusts on the
same winds, ``--play`` runs, for each finished run (``summary.complete_runs``, seeds 0-4) of
the methods and each wind model of ``MODELS`` it has not been attacked under,

    python harlac.py attack RUN --winds zero push-away push-along-velocity corner+++ ... corner---
        [learned] --sigma 7 --episodes 512 --tau-mean T --a-max A

into the run's own attack.csv (rows of the other model are kept: a row is keyed by its wind
model). ``learned``: the run's own wind, where it has one; no fresh agent (``reproduce`` trains
one under the run's own model; a second one, 2 M env steps a run, is left out) and no
``dr`` (its wind blows no adversarial mean, so it is the same under either model).
``python -m experiments.claim`` then prints an attack table per wind model. Without
``--play`` it prints, per run and model, Team A's success against the worst held corner.
"""

import os

from experiments import parser  # first: it sets OpenMP's wait policy before torch loads
from adversary import ATTACK_EPISODES, CORNERS, WORST_CORNER  # noqa: I001
from attack_rows import KIT_MODEL, missing_winds, played_rows
from constants import SEA_STATE_SIGMA
from reproduce import ATTACK_SIGMA
import runs
from summary import complete_runs

GUST_MODEL = (0.5, 16.0)  # the gusting variants' tau_mean_s, a_max_mps2 (results/experiments/authority)
MODELS = (KIT_MODEL, GUST_MODEL)
METHODS = ("harl-ac", "dr", "harl-ac-gust-corners")


def winds_of(run):
    """The winds played against ``run`` under each model: zero, the two scripted pushes, the 8
    corners and the run's own learned wind where it has one."""
    learned = ("learned",) if runs.read_config(run).method == "harl-ac" else ()
    return ("zero", "push-away", "push-along-velocity", *CORNERS, *learned)


def to_play(run, model):
    """The winds of ``winds_of`` that the run's attack.csv lacks under ``model`` (final checkpoint,
    sigma 7, 512 episodes)."""
    lacking = set(missing_winds(run, runs.trained_steps(run), ATTACK_SIGMA, ATTACK_EPISODES, 0, wind_model=model))
    return tuple(w for w in winds_of(run) if w in lacking)


def play(run, model, winds, progress=True):
    """``attack`` of ``winds`` against the run's final Team A under ``model``, into the run's
    attack.csv; returns whether a Ctrl-C stopped it."""
    import attack  # torch only when something is played
    return attack.attack(run, sigma=ATTACK_SIGMA, episodes=ATTACK_EPISODES, winds=winds, progress=progress,
                         wind_model=model)[1]


def worst_corner(run, model):
    """Team A's success (%) against the worst held corner under ``model``, and which, or None."""
    rows = {r["wind"]: r for r in played_rows(run, runs.trained_steps(run), ATTACK_SIGMA, ATTACK_EPISODES, 0,
                                                wind_model=model)}
    worst = rows.get(WORST_CORNER)
    return (100 * float(worst["success"]), worst["corner"]) if worst else None


def main():
    cli = parser(__spec__.name, __doc__)
    cli.add_argument("--play", action="store_true", help="play what is missing (else only print what is played)")
    cli.add_argument("--methods", nargs="+", default=METHODS, metavar="M",
                     help=f"methods or kit variants whose runs to attack (default {' '.join(METHODS)})")
    cli.add_argument("--results", default="results", help="folder of the run folders (default results)")
    cli.add_argument("--no-progress", action="store_true", help="no progress bars")
    args = cli.parse_args()
    if not os.path.isdir(args.results):
        cli.error(f"--results: no folder {args.results}")
    found = [r for m in args.methods for r in complete_runs(args.results, m, 5, tuple(SEA_STATE_SIGMA))[0]]
    if not found:
        cli.error(f"--methods: no finished run of {' '.join(args.methods)} in {args.results}")
    if args.play:
        for run in found:
            for model in MODELS:
                winds = to_play(run, model)
                if winds and play(run, model, winds, not args.no_progress):
                    print("interrupted: run the same command to go on")
                    return
    heads = [f"worst corner at {t:g} s, {a:g}" for t, a in MODELS]
    print(f"| run | {' | '.join(heads)} |\n|---" + "|---" * len(MODELS) + "|")
    for run in found:
        got = [worst_corner(run, m) for m in MODELS]
        print(f"| {os.path.basename(run)} | " + " | ".join(f"{s:.1f} ({c})" if s is not None else "-"
                                                          for s, c in (g or (None, None) for g in got)) + " |")


if __name__ == "__main__":
    main()
