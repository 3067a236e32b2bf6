"""Does the wind population find the hardest constant wind when its members search (exploit the hardest, explore its mirror images)?

Run from the repo root: ``python -m experiments.wind_search [--play] [--no-progress]``.
A Ctrl-C while playing keeps what was played; the same command goes on from there.

Two measurements, each against the worst of the 8 held corners of the action box under the same
wind model, at sigma 7, 256 episodes a wind unless said (``attack``):

1. **The cheap test** (``FRESH_TESTS``): a fresh wind population (K members, 3 or 8, Team B's
   HAPPO) trained 1 M env steps against a frozen final Team A, with the search off (``none``)
   or on (``exploit``, train's ``--wind-search``, at a margin), then played at its means: the
   population (env i by member i mod K, attack's ``fresh``) and each member alone
   (``fresh-m0`` ... ``fresh-m<K-1>``). ``--play`` runs

       python harlac.py attack RUN --winds fresh fresh-m0 ... fresh-m<K-1> --sigma 7
           --episodes 256 --steps 1000000 --fresh-search S [--fresh-search-margin G]
           --fresh-members K --fresh-init I --fresh-mean-scale S --tau-mean T --a-max A
           --out results/experiments/wind-search/fresh/<name>

   for each test whose folder lacks them; the searchless tests of the authority map's runs are
   read from ``results/experiments/authority/`` (``python -m experiments.authority``), where
   the members were played with ``--fresh-wind``.
2. **The gate** of each training run of ``RUNS`` (``python -m experiments.gate RUN --play
   --episodes 256``, which ``--play`` runs; the kit's variant's two runs, ``VARIANT_RUNS``, at
   512, the reproduction's): the run's own wind at its means, the population or its hardest
   member, at or below the worst corner at each stage-3 snapshot.

Prints both as Markdown tables and writes ``results/experiments/wind-search/fresh.csv``.
"""

import os

from experiments import data_dir, parser  # first: it sets OpenMP's wait policy before torch loads
from adversary import CORNERS, WORST_CORNER  # noqa: I001
from attack_rows import authority, own_wind, played_rows
import runs

SIGMA, EPISODES, STEPS = 7.0, 256, 1_000_000
GUST = "results/experiments/authority-schedule/harl-ac-gust-seed0"  # the authority schedule's run, no search
MAP = "results/experiments/authority"
# name -> (run, (tau_mean_s, a_max_mps2), search, margin, members, where they start: train's
# --wind-happo member_init, their mean scale: mean_scale); name None: the authority map's folder
FRESH_TESTS = (
    (None, "results/harl-ac-seed0", (0.5, 16.0), "none", None, 3, "zero", 1.0),
    (None, "results/harl-ac-seed1", (0.5, 16.0), "none", None, 3, "zero", 1.0),
    (None, "results/harl-ac-seed2", (0.5, 16.0), "none", None, 3, "zero", 1.0),
    ("harl-ac-seed2-tau0.5-amax16-exploit", "results/harl-ac-seed2", (0.5, 16.0), "exploit", 0.05, 3, "zero", 1.0),
    (None, "results/harl-ac-seed0", (4.0, 4.0), "none", None, 3, "zero", 1.0),
    ("harl-ac-seed0-tau4-amax4-exploit", "results/harl-ac-seed0", (4.0, 4.0), "exploit", 0.05, 3, "zero", 1.0),
    ("harl-ac-gust-seed0-none", GUST, (0.5, 16.0), "none", None, 3, "zero", 1.0),
    ("harl-ac-gust-seed0-exploit", GUST, (0.5, 16.0), "exploit", 0.05, 3, "zero", 1.0),
    ("harl-ac-gust-seed0-exploit-margin0", GUST, (0.5, 16.0), "exploit", 0.0, 3, "zero", 1.0),
    ("harl-ac-seed0-tau0.5-amax16-members8", "results/harl-ac-seed0", (0.5, 16.0), "none", None, 8, "zero", 1.0),
    ("harl-ac-seed2-tau0.5-amax16-members8", "results/harl-ac-seed2", (0.5, 16.0), "none", None, 8, "zero", 1.0),
    ("harl-ac-gust-seed0-members8", GUST, (0.5, 16.0), "none", None, 8, "zero", 1.0),
    ("harl-ac-seed0-tau0.5-amax16-members8-exploit-margin0", "results/harl-ac-seed0", (0.5, 16.0), "exploit", 0.0, 8, "zero", 1.0),
    ("harl-ac-seed2-tau0.5-amax16-members8-exploit-margin0", "results/harl-ac-seed2", (0.5, 16.0), "exploit", 0.0, 8, "zero", 1.0),
    ("harl-ac-gust-seed0-members8-exploit-margin0", GUST, (0.5, 16.0), "exploit", 0.0, 8, "zero", 1.0),
    ("harl-ac-seed0-tau0.5-amax16-members8-corners-exploit-margin0", "results/harl-ac-seed0", (0.5, 16.0), "exploit", 0.0, 8, "corners", 1.0),
    ("harl-ac-seed2-tau0.5-amax16-members8-corners-exploit-margin0", "results/harl-ac-seed2", (0.5, 16.0), "exploit", 0.0, 8, "corners", 1.0),
    ("harl-ac-gust-seed0-members8-corners-exploit-margin0", GUST, (0.5, 16.0), "exploit", 0.0, 8, "corners", 1.0),
    ("harl-ac-seed0-tau0.5-amax16-members8-corners", "results/harl-ac-seed0", (0.5, 16.0), "none", None, 8, "corners", 1.0),
    ("harl-ac-seed2-tau0.5-amax16-members8-corners", "results/harl-ac-seed2", (0.5, 16.0), "none", None, 8, "corners", 1.0),
    ("harl-ac-gust-seed0-members8-corners", GUST, (0.5, 16.0), "none", None, 8, "corners", 1.0),
    ("harl-ac-seed0-tau0.5-amax16-members8-corners-scale1.1", "results/harl-ac-seed0", (0.5, 16.0), "none", None, 8,
     "corners", 1.1),
    ("harl-ac-seed2-tau0.5-amax16-members8-corners-scale1.1", "results/harl-ac-seed2", (0.5, 16.0), "none", None, 8,
     "corners", 1.1),
    ("harl-ac-gust-seed0-members8-corners-scale1.1", GUST, (0.5, 16.0), "none", None, 8, "corners", 1.1),
)
VARIANT_RUNS = ("results/harl-ac-gust-corners-seed0", "results/harl-ac-gust-corners-seed1")  # the kit's variant's
RUNS = (GUST, "results/experiments/wind-search/harl-ac-gust-exploit-seed0",
        "results/experiments/wind-search/harl-ac-gust-exploit-margin0-seed0",
        "results/experiments/wind-search/harl-ac-gust-members8-seed0",
        "results/experiments/wind-search/harl-ac-gust-members8-seed1",
        "results/experiments/wind-search/harl-ac-gust-members8-exploit-margin0-seed0",
        "results/experiments/wind-search/harl-ac-gust-members8-exploit-margin0-seed1",
        "results/experiments/wind-search/harl-ac-gust-members8-exploit-margin0-every4-seed0",
        "results/experiments/wind-search/harl-ac-gust-members8-corners-seed0",
        "results/experiments/wind-search/harl-ac-gust-members8-corners-seed1",
        "results/experiments/wind-search/harl-ac-gust-members8-corners-scale1.1-seed0",
        "results/experiments/wind-search/harl-ac-gust-members8-corners-scale1.1-seed1",
        *VARIANT_RUNS)
KEYS = ("run", "tau_mean_s", "a_max_mps2", "search", "margin", "members", "init", "mean_scale", "fresh", "hardest_member", "member", "worst_corner",
        "corner", "holds")


def gate_episodes(run):
    """Episodes a wind of a run's gate: the kit's variant's runs at the gate's (and the
    reproduction's attack's) 512, which replaced their 256-episode rows; the lever runs at 256."""
    return __import__("experiments.gate.__main__", fromlist=["EPISODES"]).EPISODES if run in VARIANT_RUNS else EPISODES


def own_corners(run):
    """(ties, harder, weaker): each member of an 8-member run against the corner it starts on
    (``member_init=corners``: member k on ``CORNERS``' k-th) at every snapshot and wind model its
    attack.csv played at sigma 7, the gate's episodes (``played_rows``: ``learned-m<k>`` and that corner)."""
    counts = [0, 0, 0]
    played = {(r["checkpoint_step"], authority(r)) for r in runs.read_csv(os.path.join(run, "attack.csv"))}
    for step, model in sorted(played):
        have = {r["wind"]: float(r["success"])
                for r in played_rows(run, step, SIGMA, gate_episodes(run), 0, wind_model=model)}
        for k, corner in enumerate(CORNERS):
            if f"learned-m{k}" in have and corner in have:
                member, held = have[f"learned-m{k}"], have[corner]
                counts[0 if member == held else 1 if member < held else 2] += 1
    return tuple(counts)


def start(row):
    """`` (corners)`` for a population started on the corners (`` (corners, mean x1.1)`` with its mean
    scaled), else nothing."""
    scale = "" if float(row["mean_scale"]) == 1.0 else f", mean x{float(row['mean_scale']):g}"
    return "" if row["init"] == "zero" and not scale else f" ({row['init']}{scale})"


def fresh_dir(name, run, model):
    """Where a test's fresh rows are: its own folder, or the authority map's for ``run`` and ``model``."""
    if name:
        return os.path.join(data_dir("wind-search"), "fresh", name)
    return os.path.join(MAP, os.path.basename(run), f"tau{model[0]:g}-amax{model[1]:g}")


def rows_of(run, out, model):
    """wind -> row of the final Team A's attack rows in ``out`` under ``model`` (no fresh-length rule)."""
    return {r["wind"]: r for r in played_rows(run, runs.trained_steps(run), SIGMA, EPISODES, 0, out, model)}


def worst_corner(run, model):
    """The worst held corner's row for the final Team A of ``run`` under ``model``: from the
    authority map's folder, or the run's own attack.csv."""
    for out in (fresh_dir(None, run, model), run):
        if os.path.exists(os.path.join(out, "attack.csv")):
            found = rows_of(run, out, model).get(WORST_CORNER)
            if found:
                return found
    return None


def fresh_members(k):
    """The fresh population's members alone: fresh-m0 ... fresh-m<k-1>."""
    return tuple(f"fresh-m{i}" for i in range(k))


def test_row(name, run, model, search, margin, members, init, mean_scale):
    have = rows_of(run, fresh_dir(name, run, model), model)
    hardest = own_wind(have, fresh_members(members))[0]
    worst = worst_corner(run, model)
    pct = lambda r: f"{100 * float(r['success']):.1f}" if r else ""  # noqa: E731
    return {"run": os.path.basename(run), "tau_mean_s": f"{model[0]:g}", "a_max_mps2": f"{model[1]:g}",
            "search": search, "margin": "" if margin is None else f"{margin:g}", "members": members, "init": init,
            "mean_scale": f"{mean_scale:g}",
            "fresh": pct(have.get("fresh")),
            "hardest_member": pct(hardest), "member": hardest["wind"] if hardest else "", "worst_corner": pct(worst),
            "corner": worst["corner"] if worst else "",
            "holds": "" if not (hardest and worst) else
            "yes" if float(hardest["success"]) <= float(worst["success"]) else "no"}


def play_test(name, run, model, search, margin, members, init, mean_scale, progress):
    """Train and play a test's fresh population, or the members, where its folder lacks them (the
    map's tests are played by ``python -m experiments.authority --play --fresh``); True if stopped."""
    have = rows_of(run, fresh_dir(name, run, model), model)
    todo = tuple(w for w in ("fresh", *fresh_members(members)) if w not in have)
    if not name or not todo:
        return False
    import attack  # torch only when something is played
    return attack.attack(run, sigma=SIGMA, episodes=EPISODES, steps=STEPS, winds=todo, out=fresh_dir(name, run, model),
                         progress=progress, wind_model=model, wind_search=search, search_margin=margin,
                         fresh_members=members, fresh_init=init, fresh_mean_scale=mean_scale)[1]


def main(argv=None):
    cli = parser("experiments.wind_search", __doc__)
    cli.add_argument("--play", action="store_true", help="play the missing tests and gates (else only read them)")
    cli.add_argument("--no-progress", action="store_true", help="no progress bars")
    args = cli.parse_args(argv)
    gate = __import__("experiments.gate.__main__", fromlist=["snapshot_rows"])
    if args.play:
        for test in FRESH_TESTS:
            if play_test(*test, not args.no_progress):
                return print("interrupted: run the same command to go on")
    rows = [test_row(*test) for test in FRESH_TESTS]
    runs.write_csv(os.path.join(data_dir("wind-search"), "fresh.csv"), KEYS, rows)
    print("| Team A of | tau_mean (s), a_max (m/s^2) | members (start) | search (margin) | fresh population "
          "| its hardest member | worst corner | at or below |\n|---|---|---|---|---|---|---|---|")
    for r in rows:
        search = r["search"] + (f" ({r['margin']})" if r["margin"] else "")
        print(f"| {r['run']} | {r['tau_mean_s']}, {r['a_max_mps2']} | {r['members']}{start(r)} | {search} | {r['fresh']} | "
              f"{r['hardest_member']} ({r['member'][-2:]}) | {r['worst_corner']} ({r['corner'][-3:]}) | {r['holds']} |")
    print(f"\nOf {len(rows)} tests the hardest member is at or below the worst corner in "
          f"{sum(r['holds'] == 'yes' for r in rows)}.\n")
    for run in RUNS:
        if not os.path.exists(os.path.join(run, "config.json")):
            print(f"{run}: not trained yet")
            continue
        snaps, stopped = gate.snapshot_rows(run, gate_episodes(run), args.play, not args.no_progress)
        if stopped:
            return print("interrupted: run the same command to go on")
        print(f"{os.path.basename(run)} ({gate_episodes(run)} episodes a wind):\n\n| snapshot (M) | level | learned | hardest member | worst corner | at or below |"
              "\n|---|---|---|---|---|---|")
        for r in snaps:
            print(f"| {int(r['checkpoint_step']) / 1e6:.1f} | {r['authority']} | {r['learned']} | "
                  f"{r['hardest_member']} ({r['member'][-2:]}) | {r['worst_corner']} ({r['corner'][-3:]}) | {r['holds']} |")
        print(f"\nthe run's own wind at or below the worst corner at {sum(r['holds'] == 'yes' for r in snaps)} of "
              f"{len(snaps)} stage-3 snapshots (gate: >= {gate.GATE_SNAPSHOTS} of 8)\n")
        if runs.read_config(run).wind_happo.get("member_init") == "corners":
            ties, harder, weaker = own_corners(run)
            print(f"members against the corners they start on, of {ties + harder + weaker} member-snapshots: "
                  f"{ties} ties, {harder} harder, {weaker} weaker\n")


if __name__ == "__main__":
    main()
