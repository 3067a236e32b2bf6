"""How much does a constant wind a few percent short of a corner change Team A's success?

Run from the repo root: ``python -m experiments.corner_scale [RUN] [--corner C] [--no-progress]``.

A wind member that sits in a corner of the action box plays, at its means, tanh(u) on each
axis: the corner itself only once float32 rounds tanh(u) to 1 (u past about 9), a little short
of it before (tanh(2) = 0.964, where ``networks.MEAN_BOUND``'s optional penalty begins). This
plays the corner held at 1, at tanh(2) and at 0.98 of the box, on the same seeds
(``attack.play_wind``, sigma 7, 256 episodes, the gusting wind model tau_mean 0.5 s, a_max 16
m/s^2), against the final Team A of RUN (default results/harl-ac-seed0, corner ``corner---``,
its worst held corner under that model), and writes
``results/experiments/wind-search/corner-scale.csv``: how far apart two nearly equal winds'
success rates lie, the resolution of the gate's "at or below the worst corner".
"""

import dataclasses
import os

from experiments import data_dir, parser  # first: it sets OpenMP's wait policy before torch loads
import numpy as np  # noqa: I001
from tqdm import tqdm

import adversary
import runs

SIGMA, EPISODES, MODEL = 7.0, 256, (0.5, 16.0)
SCALES = (1.0, float(np.tanh(2.0)), 0.98)
KEYS = ("run", "corner", "scale", "tau_mean_s", "a_max_mps2", "sigma", "episodes", "success", "crash", "timeout")


def main(argv=None):
    cli = parser(__spec__.name, __doc__)
    cli.add_argument("run", nargs="?", default="results/harl-ac-seed0", help="a finished run folder")
    cli.add_argument("--corner", choices=tuple(adversary.CORNERS), default="corner---", help="the corner held")
    cli.add_argument("--no-progress", action="store_true", help="no progress bars")
    args = cli.parse_args(argv)
    if not os.path.exists(os.path.join(args.run, "checkpoint.pt")):
        cli.error(f"RUN: {args.run} has no checkpoint.pt: is it a finished run's folder?")
    import attack  # torch only when something is played
    from wind import WIND
    team_a = runs.load_policy(args.run)
    constants = dataclasses.replace(WIND, tau_mean_s=MODEL[0], a_max_mps2=MODEL[1])
    rows = []
    for scale in SCALES:
        with tqdm(total=EPISODES, unit="episode", disable=args.no_progress, desc=f"{scale:.3f}") as bar:
            r = attack.play_wind(team_a, adversary.corner_wind(args.corner, scale), SIGMA, EPISODES, 64, 0, bar.update, 1,
                                 constants)
        rows.append({"run": os.path.basename(os.path.normpath(args.run)), "corner": args.corner, "scale": f"{scale:.3f}",
                     "tau_mean_s": MODEL[0], "a_max_mps2": MODEL[1], "sigma": SIGMA, "episodes": EPISODES,
                     **{k: r[k] for k in ("success", "crash", "timeout")}})
        print(f"{args.corner} x {scale:.3f}: success {100 * r['success']:.1f}%", flush=True)
    path = os.path.join(data_dir("wind-search"), "corner-scale.csv")
    kept = [r for r in (runs.read_csv(path) if os.path.exists(path) else [])
            if (r["run"], r["corner"]) != (rows[0]["run"], args.corner)]
    runs.write_csv(path, KEYS, kept + rows)


if __name__ == "__main__":
    main()
