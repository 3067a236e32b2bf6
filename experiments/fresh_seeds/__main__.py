"""How far does one fresh wind agent's rate move with its seed, and which runs stay at or above the paper's single wind agent with several fresh agents a run?

Run from the repo root: ``python -m experiments.fresh_seeds [FOLDER ...] [--seeds N] [--play]``.
A Ctrl-C while playing keeps what was played; the same command goes on from there.

The fresh attack (``harlac.py attack RUN --winds fresh --sigma 7``) trains one wind agent for
2 M env steps against the run's frozen final Team A and plays it for 512 episodes; its seed
sets both the agent's training and the episodes. Seed 0 is the run's own attack.csv; seeds
1 .. N-1 are played, with ``--play``, into a folder of the run:

    python harlac.py attack RUN --winds fresh --sigma 7 --seed k --out RUN/fresh-seed<k>

for the runs of the paper's single wind agent, ``results/experiments/single-wind/harl-ac-seed*``
(the reference), and those of each FOLDER (default ``results/``, the kit's HARL-AC, and every
``results/experiments/wind-*/`` with runs). Per run it reports each agent's rate, their mean (N x 512 episodes: the rate of a
fresh attack with its seed's noise averaged out) and their minimum (the strongest of the N
agents: the attack a user who trains N would keep). The reference of each is the median over
the five single-agent runs of the same, so a run and the reference are measured the same way.
Writes ``results/experiments/fresh-seeds/summary.csv`` (a row per run).
"""

import glob
import os
import statistics

from experiments import data_dir, parser  # first: it sets OpenMP's wait policy before torch loads
from attack_rows import final_attack_rows, played_rows  # noqa: I001
from adversary import ATTACK_EPISODES, FRESH_STEPS
import runs

SIGMA = 7.0
AGENTS = 3  # fresh agents a run by default, seeds 0 .. 2
REFERENCE = os.path.join("results", "experiments", "single-wind", "harl-ac-seed*")  # the paper's single wind agent
KEYS = ("group", "run", "rates", "mean", "min", "reference_mean", "reference_min", "mean_ok", "min_ok")


def seed_dir(run, seed):
    """Where the attack of the run's fresh agent of ``seed`` (> 0) is kept."""
    return os.path.join(run, f"fresh-seed{seed}")


def fresh_rate(run, seed):
    """Team A's success (%) against the fresh agent of ``seed`` at the final checkpoint, or None
    if that agent was not played: seed 0 from the run's attack.csv, others from seed_dir."""
    rows = (final_attack_rows(run, SIGMA) if seed == 0 else
            played_rows(run, runs.trained_steps(run), SIGMA, ATTACK_EPISODES, FRESH_STEPS, seed_dir(run, seed)))
    got = [r for r in rows if r["wind"] == "fresh"]
    return 100 * float(got[0]["success"]) if got else None


def fresh_rates(run, seeds):
    """fresh_rate of each seed in ``range(seeds)`` (None where not played)."""
    return [fresh_rate(run, seed) for seed in range(seeds)]


def play(run, seed, progress=True):
    """Train and play the run's fresh agent of ``seed`` (attack.py, with its progress bars);
    returns whether a Ctrl-C stopped it (the rows already played are kept)."""
    import attack  # torch only when something is played
    return attack.attack(run, sigma=SIGMA, seed=seed, winds=("fresh",), out=seed_dir(run, seed), progress=progress)[1]


def main():
    cli = parser(__spec__.name, __doc__)
    cli.add_argument("folders", nargs="*", help="folders of a learner's run folders (default results/ and "
                     "results/experiments/wind-*)")
    cli.add_argument("--seeds", type=int, default=AGENTS, help=f"fresh agents a run, seeds 0 .. N-1 (default {AGENTS})")
    cli.add_argument("--play", action="store_true", help="train and play the fresh agents not yet played")
    cli.add_argument("--no-progress", action="store_true", help="no progress bars while playing")
    args = cli.parse_args()
    if args.seeds < 1:
        cli.error("--seeds must be at least 1")
    folders = args.folders or [f for f in ["results"] + sorted(glob.glob(os.path.join("results", "experiments", "wind-*")))
                               if glob.glob(os.path.join(f, "harl-ac-seed*", "attack.csv"))]
    groups = [("reference", sorted(glob.glob(REFERENCE)))]
    groups += [(os.path.basename(f.rstrip("/")), sorted(glob.glob(os.path.join(f, "harl-ac-seed*")))) for f in folders]
    table = []
    for group, found in groups:
        for run in found:
            rates = fresh_rates(run, args.seeds)
            for seed in [s for s, r in enumerate(rates) if r is None and s > 0] if args.play else ():
                if play(run, seed, progress=not args.no_progress):  # seed 0 is the run's own attack's
                    print("interrupted: run the same command again to play the rest")
                    return 1
                rates[seed] = fresh_rate(run, seed)
            if None in rates:
                print(f"{run}: fresh agents of seeds {[s for s, r in enumerate(rates) if r is None]} not played, "
                      "left out (seed 0: `harlac.py attack RUN --sigma 7`; others: --play)")
                continue
            table.append({"group": group, "run": os.path.basename(run), "rates": " ".join(f"{r:.1f}" for r in rates),
                          "mean": statistics.fmean(rates), "min": min(rates)})
    ref = [r for r in table if r["group"] == "reference"]
    if not ref:
        print(f"no run of {REFERENCE} has all {args.seeds} fresh agents: nothing to hold the runs against")
        return 1
    ref_mean, ref_min = statistics.median(r["mean"] for r in ref), statistics.median(r["min"] for r in ref)
    for r in table:
        r.update(reference_mean=ref_mean, reference_min=ref_min, mean_ok=r["mean"] >= ref_mean,
                 min_ok=r["min"] >= ref_min)
    runs.write_csv(os.path.join(data_dir("fresh-seeds"), "summary.csv"), KEYS, table)
    print(f"reference (median of {len(ref)} single-agent runs): mean {ref_mean:.1f}%, min {ref_min:.1f}% "
          f"over {args.seeds} fresh agents a run")
    print("| group | run | fresh agents' success (seeds 0..) | mean | min | mean >= ref | min >= ref |")
    print("|---|---|---|---|---|---|---|")
    for r in table:
        print(f"| {r['group']} | {r['run']} | {r['rates']} | {r['mean']:.1f} | {r['min']:.1f} | "
              f"{'yes' if r['mean_ok'] else 'no'} | {'yes' if r['min_ok'] else 'no'} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
