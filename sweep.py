"""Where does each policy break? Evaluation over a grid of Dryden sigma x wind-speed cap V_max.

The paper's out-of-distribution test (Sec. 4.3) raises sigma alone. With the evaluation's
V_max of 13 m/s the wind sits at that clamp most of the time from sea state 7 on, so sea
states 7, 8 and 10 are nearly one condition. ``python harlac.py sweep RUN_DIR...`` evaluates
each run's Team A (mean actions) in the evaluation conditions (stage 3, the DR wind, waves on,
the same seeds for every run) at every (sigma, V_max) of the grid, into ``sweep.csv``; ``python
harlac.py figures`` draws ``figures/robustness.png`` from it. A sweep.csv that holds rows of
other conditions (runs, grid points, episodes or checkpoints) is not written over without
``--overwrite`` (``refuse_replacing``): ``figures`` and the summary count every row in it.

torch and PyBullet (through ``runs`` and ``evaluation``) are imported where they are used, so
that the command line (``command``, at the end) reads the grid's defaults below without them.

| symbol   | code name     | units |
|----------|---------------|-------|
| sigma    | ``sigma``     | m/s   |
| V_max    | ``v_max``     | m/s (the stage-3 cap of ``wind.WindConstants.v_max_mps``) |
"""

import dataclasses
import os

from constants import SEA_STATE_SIGMA
from wind import WIND

SWEEP_SIGMAS = tuple(SEA_STATE_SIGMA[s] for s in (4, 5, 7, 8, 10))  # 4, 7, 16, 25, 40 m/s
SWEEP_V_MAX = (8.0, 13.0, 18.0, 23.0, 28.0)  # 13 is the evaluation's cap (WindConstants.v_max_mps)
SWEEP_EPISODES = 256  # the default of --episodes, per grid point
# Roughly the episodes one core plays a second (mean actions, 64 envs, stage-3 scenes): a
# default sweep of one run, 6,400 episodes, took 108 s beside two other jobs on the 2 cores.
# The estimates of `sweep`'s and `reproduce`'s start lines.
EPISODES_PER_S = 60
SWEEP_KEYS = ("run", "method", "seed", "sigma", "v_max", "episodes", "success", "crash", "timeout", "checkpoint_step")


def wind_with_cap(v_max):
    """The kit's wind constants with stage 3's V_max replaced."""
    from evaluation import EVAL_STAGE

    caps = list(WIND.v_max_mps)
    caps[EVAL_STAGE] = float(v_max)
    return dataclasses.replace(WIND, v_max_mps=tuple(caps))


def play_capped(policy, sigma, v_max, episodes, num_envs=64, seed=0, on_step=None):
    """``evaluation.play_counted``'s rates of ``policy`` at one (sigma, V_max): DR wind, stage 3
    (a grid point here, the ``strong`` winds of ``heldout.py``)."""
    from evaluation import play_in_stage3

    return play_in_stage3(policy, sigma, episodes, num_envs, seed, wind_constants=wind_with_cap(v_max), on_step=on_step)


def sweep_run(run_dir, sigmas, v_maxes, episodes, num_envs=64, seed=0, on_step=None, on_sigma=None):
    """One run's rows: its Team A at every (sigma, V_max), DR wind, stage 3; ``on_sigma`` is
    called with each sigma's rows as soon as they are played."""
    import runs

    cfg, policy = runs.read_config(run_dir), runs.load_policy(run_dir)
    rows = []
    for sigma in sigmas:
        for v_max in v_maxes:
            r = play_capped(policy, sigma, v_max, episodes, num_envs, seed, on_step)
            rows.append({"run": run_dir, "method": cfg.variant, "seed": cfg.seed, "sigma": sigma, "v_max": v_max,
                         **{k: r[k] for k in ("episodes", "success", "crash", "timeout")},
                         "checkpoint_step": policy.env_step})
        if on_sigma:
            on_sigma(rows[-len(v_maxes):])
    return rows


def start_line(run_dirs, sigmas, v_maxes, counted):
    """What a sweep will play, ``counted`` episodes a grid point, and roughly how long it takes
    on one core (``EPISODES_PER_S``)."""
    from flags import rough_duration

    total = counted * len(sigmas) * len(v_maxes) * len(run_dirs)
    return (f"sweep {len(run_dirs)} run(s) over {len(sigmas)} sigma(s) x {len(v_maxes)} V_max cap(s), {counted:,} "
            f"episodes a point: {total:,} episodes, roughly {rough_duration(total / EPISODES_PER_S)} on one core")


def sigma_line(rows):
    """One run's rows at one sigma as one line: success at each V_max (a log's feedback where
    no bar is drawn)."""
    return (f"  {os.path.normpath(rows[0]['run'])}, sigma {float(rows[0]['sigma']):g}: success "
            + " / ".join(f"{r['success']:.3f}" for r in rows)
            + " at V_max " + " / ".join(f"{float(r['v_max']):g}" for r in rows) + " m/s")


def sweep_covers(run_dir, steps, sigmas, v_maxes, episodes, path=None):
    """Whether ``path`` (default RUN_DIR/sweep.csv) holds the run's checkpoint of ``steps`` env
    steps at every (sigma, V_max) of the grid with at least ``episodes`` each."""
    import runs

    return runs.csv_covers(path or os.path.join(run_dir, "sweep.csv"), steps,
                           lambda r: (float(r["sigma"]), float(r["v_max"])),
                           [(float(s), float(v)) for s in sigmas for v in v_maxes], episodes)


def sweep_condition(row):
    """What a sweep.csv row measured (a row of the file or one to be written)."""
    return (f"{os.path.normpath(row['run'])} at sigma {float(row['sigma']):g}, V_max {float(row['v_max']):g}, "
            f"{row['episodes']} episodes, checkpoint {row['checkpoint_step']}")


def refuse_replacing(out_csv, run_dirs, sigmas, v_maxes, episodes, num_envs):
    """FileExistsError (one line naming --out and --overwrite) where ``out_csv`` holds rows of
    other conditions than this sweep's; a file of the same conditions may be written again."""
    import runs
    from evaluation import counted_episodes

    counted = counted_episodes(episodes, num_envs)
    wanted = [sweep_condition({"run": run, "sigma": s, "v_max": v, "episodes": counted,
                               "checkpoint_step": runs.trained_steps(run)})
              for run in run_dirs for s in sigmas for v in v_maxes]
    runs.refuse_replacing(out_csv, runs.other_conditions(out_csv, sweep_condition, wanted))


def sweep(run_dirs, sigmas=SWEEP_SIGMAS, v_maxes=SWEEP_V_MAX, episodes=SWEEP_EPISODES, num_envs=64, seed=0, progress=True,
          out_csv=None):
    """Every run's rows, in order (``sweep_run``), after a start line (``start_line``), with
    one progress bar over all episodes or, without it, a line a run and sigma (``sigma_line``);
    with ``out_csv``, the rows so far are written after each run (a Ctrl-C keeps them)."""
    from tqdm import tqdm

    import runs
    from evaluation import counted_episodes

    quota = counted_episodes(episodes, num_envs)
    print(start_line(run_dirs, sigmas, v_maxes, quota), flush=True)
    on_sigma = None if progress else lambda done: print(sigma_line(done), flush=True)  # no bar: a line a sigma
    rows = []
    with tqdm(total=quota * len(sigmas) * len(v_maxes) * len(run_dirs), unit="episode", disable=not progress) as bar:
        for run in run_dirs:
            bar.set_postfix_str(run)
            rows += sweep_run(run, sigmas, v_maxes, episodes, num_envs, seed, bar.update, on_sigma)
            if out_csv:
                runs.write_csv(out_csv, SWEEP_KEYS, rows)
    return rows


# ----------------------------------------------------------------- the command line
def command(argv):
    """`python harlac.py sweep RUN_DIR...`: success over a grid of sigma x V_max -> sweep.csv."""
    from flags import ROUND_UP, Parser, check_run_folder, count, fail, non_negative, show_progress, speed

    parser = Parser(prog="harlac.py sweep", description="Evaluate each run's Team A (mean "
                    "actions, DR wind, stage 3, waves on) at every Dryden sigma x wind-speed cap "
                    "V_max of a grid (sweep.py) and write sweep.csv.")
    parser.add_argument("run_dirs", nargs="+", metavar="RUN_DIR", help="run folders of `harlac.py train`")
    parser.add_argument("--sigma", type=speed, nargs="+", default=list(SWEEP_SIGMAS),
                        help=f"sigmas in m/s (default {' '.join(map(str, SWEEP_SIGMAS))})")
    parser.add_argument("--v-max", type=speed, nargs="+", default=list(SWEEP_V_MAX),
                        help=f"wind-speed caps in m/s (default {' '.join(map(str, SWEEP_V_MAX))})")
    parser.add_argument("--episodes", type=count, default=SWEEP_EPISODES,
                        help=f"episodes per grid point (default {SWEEP_EPISODES}); {ROUND_UP}")
    parser.add_argument("--seed", type=non_negative, default=0, help="seed of the evaluation envs (default 0)")
    parser.add_argument("--num-envs", type=count, default=64, help="scenes simulated together (default 64)")
    parser.add_argument("--out", default=os.path.join("results", "sweep.csv"),
                        help="the CSV to write, row by row (default results/sweep.csv, where `figures` looks)")
    parser.add_argument("--overwrite", action="store_true", help="write over a CSV of other runs, grid points, "
                        "episodes or checkpoints (without it, sweep refuses; the same conditions are written again)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if min(args.sigma) < 0 or min(args.v_max) <= 0:
        parser.error("argument --sigma / --v-max: sigmas must be >= 0 and caps > 0")
    for run in args.run_dirs:
        check_run_folder("sweep", run)
    try:
        if not args.overwrite:
            refuse_replacing(args.out, args.run_dirs, args.sigma, args.v_max, args.episodes, args.num_envs)
        os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
        rows = sweep(args.run_dirs, args.sigma, args.v_max, args.episodes, args.num_envs, args.seed,
                     show_progress(args), args.out)
    except (FileExistsError, FileNotFoundError, ValueError) as e:
        fail("sweep", str(e))
    print(f"wrote {args.out}: {len(rows)} rows")
    return 0
