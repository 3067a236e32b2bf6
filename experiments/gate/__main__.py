"""Is a run's own wind at least as hard as every constant wind, snapshot by snapshot along stage 3?

Run from the repo root: ``python -m experiments.gate RUN [RUN ...] [--play] [--episodes 512]``.
A Ctrl-C while playing keeps what was played; the same command goes on from there.

For each of a run's stage-3 snapshots (``snapshot_step<n>.pt``, one every 2 M env steps) the
wind model in force at that snapshot is the run's authority at the snapshot's level
(``config.wind_constants``: the run's own tau_mean and a_max for a run with the fixed authority
rule; the level the bidirectional authority rule had reached for the others). ``--play`` runs

    python harlac.py attack RUN --checkpoint SNAPSHOT --winds corner+++ ... corner--- learned
        --sigma 7 --episodes E --tau-mean T --a-max A

into the run's attack.csv (rows already there, of that snapshot, sigma, wind model and at least
E episodes, are not played again); for a population of wind agents also ``learned-m0`` ... each
member alone in every env. The gate: the run's own wind at its means, the population (each env
its member) or its hardest member alone, leaves Team A no more success than the worst of the 8
held corners (``min(learned, hardest member) <= worst-corner``) at >= 6 of the run's 8 snapshots. Prints a row per snapshot and the count, and writes
``results/experiments/gate/<run>.csv``; for several runs, then a Markdown table of their counts
and how many pass.
"""

import os

from experiments import data_dir, parser  # first: it sets OpenMP's wait policy before torch loads
from adversary import CORNERS, WORST_CORNER  # noqa: I001
from attack_rows import own_wind, played_rows
from config import wind_constants
from config import team_happo
import runs

SIGMA = 7.0
EPISODES = 512  # a wind, attack's
GATE_SNAPSHOTS = 6  # of a run's 8 stage-3 snapshots
KEYS = ("run", "checkpoint_step", "authority", "tau_mean_s", "a_max_mps2", "learned", "hardest_member", "member",
        "worst_corner", "corner", "holds")


def snapshot_wind_model(cfg, state):
    """(level, (tau_mean_s, a_max_mps2)) in force at a snapshot: the bidirectional authority rule's
    level at it (0 for a snapshot without the key), or 1 (the run's own authority)."""
    level = float(state.get("authority", 0.0)) if cfg.authority_rule == "bidirectional" else 1.0
    c = wind_constants(cfg, level)
    return level, (c.tau_mean_s, c.a_max_mps2)


def snapshot_rows(run, episodes, play=False, progress=True):
    """A row per stage-3 snapshot of ``run`` (``KEYS``), playing what is missing with ``play``;
    returns (rows, stopped)."""
    cfg = runs.read_config(run)
    members = [f"learned-m{k}" for k in range(team_happo(cfg, "B").members)] if team_happo(cfg, "B").members > 1 else []
    out = []
    for path in runs.snapshots(run):
        step = runs.snapshot_step(path)
        level, model = snapshot_wind_model(cfg, runs.load_checkpoint(path))
        have = {r["wind"]: r for r in played_rows(run, step, SIGMA, episodes, 0, wind_model=model)}
        todo = tuple(w for w in (*CORNERS, "learned", *members) if w not in have)
        if todo and play:
            import attack  # torch only when something is played
            if attack.attack(run, checkpoint=path, sigma=SIGMA, episodes=episodes, winds=todo,
                             progress=progress, wind_model=model)[1]:
                return out, True
            have = {r["wind"]: r for r in played_rows(run, step, SIGMA, episodes, 0, wind_model=model)}
        learned, worst = have.get("learned"), have.get(WORST_CORNER)
        hardest, own = own_wind(have, members)
        pct = lambda r: f"{100 * float(r['success']):.1f}" if r else ""  # noqa: E731
        out.append({"run": os.path.basename(os.path.normpath(run)), "checkpoint_step": step, "authority": f"{level:.2f}",
                    "tau_mean_s": f"{model[0]:.3g}", "a_max_mps2": f"{model[1]:.3g}", "learned": pct(learned),
                    "hardest_member": pct(hardest), "member": hardest["wind"] if hardest else "",
                    "worst_corner": pct(worst), "corner": worst["corner"] if worst else "",
                    "holds": "" if not (worst and learned and (hardest or not members)) else  # all played
                    "yes" if float(own["success"]) <= float(worst["success"]) else "no"})
    return out, False


def main(argv=None):
    cli = parser("experiments.gate", __doc__)
    cli.add_argument("runs", nargs="+", metavar="RUN", help="run folders of `harlac.py train` with stage-3 snapshots")
    cli.add_argument("--play", action="store_true", help="play the snapshots' missing winds (else only read them)")
    cli.add_argument("--episodes", type=int, default=EPISODES, help=f"episodes a wind (default {EPISODES}, attack's)")
    cli.add_argument("--no-progress", action="store_true", help="no progress bars")
    args = cli.parse_args(argv)
    for run in args.runs:
        if not os.path.exists(os.path.join(run, "config.json")):
            cli.error(f"RUN: {run} holds no run (no config.json)")
    counts = {}  # run name -> its snapshot rows
    for run in args.runs:
        rows, stopped = snapshot_rows(run, args.episodes, args.play, not args.no_progress)
        runs.write_csv(os.path.join(data_dir("gate"), f"{os.path.basename(os.path.normpath(run))}.csv"), KEYS, rows)
        print(f"{'run':<28} {'step':>10} {'level':>5} {'tau':>5} {'a_max':>5} {'learned':>7} {'hardest member':>20} {'worst corner':>18} holds")
        for r in rows:
            print(f"{r['run']:<28} {r['checkpoint_step']:>10} {r['authority']:>5} {r['tau_mean_s']:>5} "
                  f"{r['a_max_mps2']:>5} {r['learned']:>7} "
                  f"{r['hardest_member'] + ' ' + r['member']:>20} {r['worst_corner'] + ' ' + r['corner']:>18} {r['holds']}")
        held = sum(r["holds"] == "yes" for r in rows)
        print(f"{rows[0]['run'] if rows else run}: its own wind at or below the worst corner at {held} of "
              f"{len(rows)} snapshots (gate: >= {GATE_SNAPSHOTS} of 8)" + (" (stopped)" if stopped else ""))
        if stopped:
            return
        counts[os.path.basename(os.path.normpath(run))] = rows
    if len(counts) > 1:
        print(gate_table(counts, args.episodes))


def gate_table(per_run, episodes):
    """Markdown of ``snapshot_rows`` of several runs ({name: rows}): a row per run (snapshots at or
    below the worst corner, of those played) and how many runs pass the gate (>= 6, of 8)."""
    counts = [(name, sum(r["holds"] == "yes" for r in rows), sum(r["holds"] != "" for r in rows), len(rows))
              for name, rows in per_run.items()]
    lines = [f"| run | own wind at or below the worst corner (sigma 7, {episodes} episodes a wind) | gate |",
             "|---|---|---|"]
    for name, held, played, snaps in counts:
        lines.append(f"| {name} | {held} of {played}" + (f" ({snaps - played} not played)" if played < snaps else "")
                     + f" | {'yes' if held >= GATE_SNAPSHOTS else 'no' if played - held > 8 - GATE_SNAPSHOTS else 'open'} |")
    passed = sum(held >= GATE_SNAPSHOTS for _, held, _, _ in counts)
    return "\n".join(lines) + f"\n\nthe gate holds in {passed} of {len(counts)} runs"


if __name__ == "__main__":
    main()
