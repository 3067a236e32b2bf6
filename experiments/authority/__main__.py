"""How hard can a wind be on a trained Team A when the adversarial mean wind is given more authority (a faster filter, a larger change limit)?

Run from the repo root: ``python -m experiments.authority [--play] [--fresh] [--runs RUN ...]``.
A Ctrl-C while playing keeps what was played; the same command goes on from there.

For the final Team A of each run (default ``results/harl-ac-seed{0,1,2}`` and
``results/dr-seed{0,1,2}``) and each wind model of ``AUTHORITIES`` (the adversarial mean wind's
filter time constant tau_mean in {4, 1, 0.5} s x its change limit a_max in {4, 16} m/s^2; the
kit's is 4 s, 4 m/s^2), ``--play`` runs

    python harlac.py attack RUN --winds zero corner+++ ... corner--- [learned] --sigma 7
        --episodes 256 --tau-mean T --a-max A --out results/experiments/authority/<run>/tau<T>-amax<A>

(``learned``: the run's own wind, harl-ac runs only), and with ``--fresh`` also a fresh wind
agent trained 1 M env steps under that wind model (``--winds fresh --steps 1000000``). Then it
writes ``results/experiments/authority/authority.csv`` (a row per run and wind model: Team A's
success against zero, the worst of the 8 held corners and which, the run's learned wind and
the fresh agent, where played; ``fresh_hardest``: its hardest member alone, ``fresh-m<k>``, where
the members were played, ``attack --winds fresh-m0 ... --fresh-wind``) and ``figures/authority.png`` (the worst corner's success per
wind model, a line per run).
"""

import os

from experiments import ROOT, data_dir, parser  # first: it sets OpenMP's wait policy before torch loads
from adversary import CORNERS, WORST_CORNER  # noqa: I001
from attack_rows import missing_winds, own_wind, played_rows
import runs

SIGMA = 7.0
EPISODES = 256  # a wind: 4 episodes per env of 64
FRESH_STEPS = 1_000_000
AUTHORITIES = tuple((tau, a_max) for tau in (4.0, 1.0, 0.5) for a_max in (4.0, 16.0))  # (tau_mean_s, a_max_mps2)
RUNS = tuple(os.path.join("results", f"{m}-seed{s}") for m in ("harl-ac", "dr") for s in range(3))
KEYS = ("run", "method", "tau_mean_s", "a_max_mps2", "zero", "worst_corner", "corner", "learned", "fresh",
        "fresh_hardest", "fresh_member")


def out_dir(run, wind_model):
    """Where the attack of ``run`` under ``wind_model`` (tau_mean_s, a_max_mps2) is kept."""
    tau, a_max = wind_model
    return os.path.join(data_dir("authority"), os.path.basename(os.path.normpath(run)), f"tau{tau:g}-amax{a_max:g}")


def winds_of(run, fresh):
    """The winds this experiment plays against ``run``: zero, the 8 corners, the run's own learned
    wind where it has one, and the fresh agent with ``fresh``."""
    learned = ("learned",) if runs.read_config(run).method == "harl-ac" else ()
    return ("zero", *CORNERS, *learned, *(("fresh",) if fresh else ()))


def to_play(run, wind_model, fresh):
    """The winds of ``winds_of`` that the run's folder for ``wind_model`` still lacks."""
    want = winds_of(run, fresh)
    have = set(want) - set(missing_winds(run, runs.trained_steps(run), SIGMA, EPISODES, FRESH_STEPS,
                                         out_dir(run, wind_model), wind_model=wind_model))
    return tuple(w for w in want if w not in have)


def play(run, wind_model, winds, progress=True):
    """``attack`` of ``winds`` against the run's final Team A under ``wind_model``; returns whether a
    Ctrl-C stopped it (the rows already played are kept)."""
    import attack  # torch only when something is played
    return attack.attack(run, sigma=SIGMA, episodes=EPISODES, steps=FRESH_STEPS, winds=winds,
                         out=out_dir(run, wind_model), progress=progress, wind_model=wind_model)[1]


def row(run, wind_model):
    """The table's row of ``run`` under ``wind_model``: success (%) against each wind played."""
    played = {r["wind"]: r for r in played_rows(run, runs.trained_steps(run), SIGMA, EPISODES, FRESH_STEPS,
                                                 out_dir(run, wind_model), wind_model)}
    pct = lambda w: f"{100 * float(played[w]['success']):.1f}" if w in played else ""  # noqa: E731
    hardest = own_wind(played, [w for w in played if w.startswith("fresh-m")])[0]
    return {"run": os.path.basename(os.path.normpath(run)), "method": runs.read_config(run).variant,
            "tau_mean_s": wind_model[0], "a_max_mps2": wind_model[1], "zero": pct("zero"),
            "worst_corner": pct(WORST_CORNER), "corner": played.get(WORST_CORNER, {}).get("corner", ""),
            "learned": pct("learned"), "fresh": pct("fresh"), "fresh_hardest": pct(hardest["wind"]) if hardest else "",
            "fresh_member": hardest["wind"] if hardest else ""}


def draw(rows, path):
    """The worst corner's success against each wind model, a line per run (harl-ac solid, dr dashed)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    labels = [f"tau {t:g} s\na_max {a:g}" for t, a in AUTHORITIES]
    fig, ax = plt.subplots(figsize=(8, 4.2))
    for name in dict.fromkeys(r["run"] for r in rows):
        mine = {(r["tau_mean_s"], r["a_max_mps2"]): r for r in rows if r["run"] == name}
        y = [float(mine[m]["worst_corner"]) if m in mine and mine[m]["worst_corner"] else float("nan")
             for m in AUTHORITIES]
        ax.plot(range(len(AUTHORITIES)), y, "o-" if name.startswith("harl-ac") else "s--", label=name)
    ax.set_xticks(range(len(AUTHORITIES)), labels)
    ax.set_ylabel("Team A success against the worst held corner (%)")
    ax.set_title("A constant wind under more authority (sigma 7, 256 episodes a corner)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main():
    cli = parser(__spec__.name, __doc__)
    cli.add_argument("--play", action="store_true", help="play what is missing (else only tabulate what is played)")
    cli.add_argument("--fresh", action="store_true", help="with --play, also train and play a fresh wind agent "
                     f"({FRESH_STEPS:,} env steps) under each wind model")
    cli.add_argument("--runs", nargs="+", default=RUNS, metavar="RUN", help="run folders (default: "
                     "harl-ac and dr seeds 0-2 of results/)")
    cli.add_argument("--wind-models", nargs="+", default=None, metavar="TAU:A_MAX",
                     help="with --play, play only these wind models of the map (e.g. 0.5:16)")
    cli.add_argument("--no-progress", action="store_true", help="no progress bars")
    args = cli.parse_args()
    try:
        chosen = AUTHORITIES if args.wind_models is None else [tuple(map(float, m.split(":"))) for m in args.wind_models]
    except ValueError:
        cli.error(f"--wind-models: each must be TAU:A_MAX (e.g. 0.5:16), got {' '.join(args.wind_models)}")
    if not set(chosen) <= set(AUTHORITIES):
        cli.error(f"--wind-models: the map's are {' '.join(f'{t:g}:{a:g}' for t, a in AUTHORITIES)}")
    for run in args.runs:
        if not os.path.exists(os.path.join(run, "config.json")):
            cli.error(f"--runs: {run} holds no run (no config.json)")
    if args.play:
        for wind_model in chosen:
            for run in args.runs:
                winds = to_play(run, wind_model, args.fresh)
                if winds and play(run, wind_model, winds, not args.no_progress):
                    print("interrupted: run the same command to go on")
                    return
    rows = [row(run, m) for m in AUTHORITIES for run in args.runs]
    path = os.path.join(data_dir("authority"), "authority.csv")
    runs.write_csv(path, KEYS, rows)
    draw(rows, os.path.join(ROOT, "figures", "authority.png"))
    print(f"{'run':<14} {'tau s':>5} {'a_max':>5} {'zero':>6} {'worst corner':>13} {'learned':>8} {'fresh':>6} {'hardest member':>15}")
    for r in rows:
        print(f"{r['run']:<14} {r['tau_mean_s']:>5g} {r['a_max_mps2']:>5g} {r['zero']:>6} "
              f"{r['worst_corner'] + ' ' + r['corner']:>13} {r['learned']:>8} {r['fresh']:>6} "
              f"{r['fresh_hardest'] + ' ' + r['fresh_member'][-2:]:>15}")
    print(f"wrote {path} and figures/authority.png")


if __name__ == "__main__":
    main()
