"""Sec. 5.1-5.2: the multi-seed reproduction of the paper's comparison, as jobs.

``python harlac.py reproduce`` runs, for every method x seed, one job of ordinary
``harlac.py`` commands in a worker process: ``train``, ``eval`` at the sea states, ``attack``
of the final Team A at stage 3's sigma (``attack.py``) and ``sweep`` of it over the sigma x
V_max grid (``sweep.py``); ``reproduce --list-jobs`` prints the same jobs as shell lines,
for other machines. A rerun skips what is finished (the checkpoint has reached the step
budget; eval.csv, attack.csv and sweep.csv cover that checkpoint as asked) and resumes what
is not, so an interrupted reproduction continues where it stopped. Then ``summary.py``
aggregates the run folders into ``summary.csv`` and the runs' sweeps into one ``sweep.csv``.
``command`` is ``harlac.py reproduce`` itself: its flags and what each mode runs.

| job part | command                                   | done when (for the run's final checkpoint) |
|----------|-------------------------------------------|--------------------------------------------|
| train    | ``train`` (``--resume`` a partial run)    | ``checkpoint.pt`` at ``--total-steps``      |
| eval     | ``eval RUN --sea-states ...``             | ``runs.eval_covers``                        |
| attack   | ``attack RUN --snapshots --sigma 7``, each stage-3 snapshot | ``attack_rows.missing_snapshot_winds`` |
|          | ``attack RUN --sigma 7`` (``--winds`` those missing; a final checkpoint that is a snapshot too only lacks ``fresh``) | ``attack_rows.missing_winds`` |
| sweep    | ``sweep RUN --out RUN/sweep.csv``         | ``sweep.sweep_covers``                      |
"""

import json
import os
import shlex
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass

from tqdm import tqdm

from adversary import ATTACK_EPISODES, FRESH_STEPS, SNAPSHOT_WINDS
from attack_rows import expected_winds, missing_snapshot_winds, missing_winds
from config import HAPPO_KEYS, TrainConfig, train_config_from_json
from curriculum import get_stage
from task import NAMED, variant_fields, variant_parts
from flags import rough_duration
from runs import config_to_json, eval_covers, read_config_dict, read_csv, run_dir, snapshots, trained_steps, write_csv
from summary import SUMMARY_KEYS, format_summary, merge_sweeps, summarize
from sweep import EPISODES_PER_S, SWEEP_EPISODES, SWEEP_KEYS, SWEEP_SIGMAS, SWEEP_V_MAX, sweep_covers

ROOT = os.path.dirname(os.path.abspath(__file__))
HARLAC = os.path.join(ROOT, "harlac.py")
PARTS = ("train", "eval", "attack", "sweep")  # what a job runs, in this order
# Implementation detail: every method's final Team A is attacked at stage 3's sigma (Table 1),
# the sigma HARL-AC and DR train stage 3 at, so that the methods meet the same winds.
ATTACK_SIGMA = get_stage(3).sigma
# Roughly the env steps one core trains a second: a default run with the machine to itself took
# 46.7-48.0 min for 20 M (results/experiments/speed); under `reproduce`, two at a time, DR's 44.4-59.0.
TRAIN_STEPS_PER_S = 7_000


# ----------------------------------------------------------------- run folders
def check_run_config(run, variant, seed, num_envs, critic_sees_clock=True, wind_happo=None):
    """A run folder that exists must hold the run asked for (same config but the budget);
    ``variant``: a name of ``task.VARIANTS``; ``wind_happo``: harl-ac's Team B settings as
    (key, value) pairs (None: the default)."""
    path = os.path.join(run, "config.json")
    if not os.path.exists(path):
        return
    method = variant_parts(variant)[0]
    # resolved as train --resume reads it: an older file's missing keys get their old meaning
    configs = [train_config_from_json(read_config_dict(run), path),
               TrainConfig(**{**variant_fields(variant), "wind_happo": wind_flag_dict(variant, wind_happo)}, seed=seed,
                           num_envs=num_envs, out=run, critic_sees_clock=critic_sees_clock)]
    for cfg in configs:  # Team B's settings as far as they differ from Team A's: {} and members=1 are one agent
        cfg.wind_happo = {k: v for k, v in cfg.wind_happo.items() if getattr(cfg.team_a_happo, k, None) != v}
    saved, want = (json.loads(config_to_json(cfg)) for cfg in configs)
    differ = sorted(k for k in want if k not in ("out", "total_steps") and saved.get(k) != want[k])
    if differ:
        raise ValueError(f"{run} holds a run with another config ({', '.join(differ)} differ from a default "
                         f"`train {' '.join(method_flags(variant, wind_happo))} --seed {seed} --num-envs {num_envs} "
                         f"{clock_flag(critic_sees_clock)}`): move it away or give reproduce another "
                         "--out" + (" (a run of another wind learner: --wind-happo gives its settings, members=1 the "
                                    "paper's single wind agent)" if "wind_happo" in differ else "") + ".")


def wind_flag_dict(variant, wind_happo):
    """TrainConfig.wind_happo for a job of ``variant`` (a name of ``task.NAMED``): the pairs given
    (harl-ac's variants only), else the variant's own (a kit variant's), else None (the method's default)."""
    if wind_happo is not None and variant_parts(variant)[0] == "harl-ac":
        return dict(wind_happo)
    return variant_fields(variant).get("wind_happo")


def wind_flags(variant, wind_happo):
    """train's ``--wind-happo KEY=VALUE ...`` for a job, or nothing."""
    pairs = wind_flag_dict(variant, wind_happo)
    return ["--wind-happo", *(f"{k}={json.dumps(v) if not isinstance(v, str) else v}" for k, v in pairs.items())] \
        if pairs else []


def method_flags(variant, wind_happo=None):
    """train's ``--method M`` for a name of ``task.NAMED``, ``--sigma-rule R`` for an ablation cell,
    a kit variant's other fields as their flags, and Team B's settings (``wind_flags``: the pairs
    ``wind_happo`` given, else the variant's own)."""
    fields = variant_fields(variant)
    method, sigma_rule = fields.pop("method"), fields.pop("sigma_rule")
    fields.pop("wind_happo", None)
    return (["--method", method] + (["--sigma-rule", sigma_rule] if variant != method else [])
            + [x for k, v in fields.items() for x in ("--" + k.replace("_", "-"), f"{v:g}" if isinstance(v, float) else str(v))]
            + wind_flags(variant, wind_happo))


def clock_flag(critic_sees_clock):
    return "--critic-sees-clock" if critic_sees_clock else "--no-critic-sees-clock"


@dataclass(frozen=True)
class JobParts:
    """What each job runs after ``train`` (``PARTS`` in order) and how: the ``attack`` and
    ``sweep`` settings are their commands' defaults (``--attack-steps`` etc. for small runs)."""

    parts: tuple = PARTS
    attack_steps: int = FRESH_STEPS
    attack_episodes: int = ATTACK_EPISODES
    sweep_episodes: int = SWEEP_EPISODES
    wind_happo: tuple = None  # harl-ac's Team B settings as (key, value) pairs (None: train's default)

    def __post_init__(self):
        if "train" not in self.parts:
            raise ValueError("--parts must include train (the other parts need a trained run)")
        if self.wind_happo is not None:
            TrainConfig(method="harl-ac", wind_happo=dict(self.wind_happo))  # a ValueError naming a bad key or value
        object.__setattr__(self, "parts", tuple(p for p in PARTS if p in self.parts))  # the order of PARTS


def job_commands(out, variant, seed, total_steps, episodes, sea_states, num_envs=64, critic_sees_clock=True,
                 job=JobParts()):
    """The ``harlac.py`` commands still needed for one method (a name of ``task.VARIANTS``) x
    seed (maybe none), in the run folder OUT/<variant>-seed<k>. A part
    after ``train`` reruns when the run trains further (its outputs name the checkpoint step);
    ``eval`` and ``sweep`` then replace the run's eval.csv and sweep.csv (``--overwrite``: the
    job's own files, of an older checkpoint or other settings), ``attack`` keeps its rule."""
    run, cmds, method = run_dir(out, variant, seed), [], variant_parts(variant)[0]
    check_run_config(run, variant, seed, num_envs, critic_sees_clock, job.wind_happo)
    steps = trained_steps(run)
    if steps < total_steps:
        if steps:
            cmds.append(["train", "--resume", run, "--total-steps", str(total_steps), "--no-progress"])
        else:  # nothing trained worth keeping (at most a few iterations before a first checkpoint)
            cmds.append(["train", *method_flags(variant, job.wind_happo), "--seed", str(seed), "--total-steps",
                         str(total_steps), "--num-envs", str(num_envs), clock_flag(critic_sees_clock),
                         "--update-threads", "1",
                         "--out", run, "--overwrite", "--no-progress"])  # one core a worker
    trained = not cmds  # the parts below evaluate the checkpoint of total_steps, not today's
    if "eval" in job.parts and not (trained and eval_covers(run, steps, sea_states, episodes)):
        cmds.append(["eval", run, "--episodes", str(episodes), "--num-envs", str(num_envs), "--overwrite",
                     "--no-progress", "--sea-states", *map(str, sea_states)])
    missing = (missing_winds(run, steps, ATTACK_SIGMA, job.attack_episodes, job.attack_steps, method=method)
               if trained else None)
    snapshots = missing_snapshot_winds(run, ATTACK_SIGMA, job.attack_episodes, method) if trained else {}
    if "attack" in job.parts and (snapshots or not trained):  # each stage-3 snapshot, the winds it lacks
        cmds.append(["attack", run, "--snapshots", "--sigma", str(ATTACK_SIGMA), "--episodes", str(job.attack_episodes),
                     "--num-envs", str(num_envs), "--no-progress"])
    if missing and steps in snapshots:  # the final checkpoint is a snapshot too: those winds are played there
        missing = [w for w in missing if w not in snapshots[steps]]
    if "attack" in job.parts and missing != []:  # every wind, or those the run's attack.csv lacks
        some = ["--winds", *missing] if missing and set(missing) != set(expected_winds(method)) else []
        cmds.append(["attack", run, "--sigma", str(ATTACK_SIGMA), "--steps", str(job.attack_steps), "--episodes",
                     str(job.attack_episodes), "--num-envs", str(num_envs), *some, "--no-progress"])
    if "sweep" in job.parts and not (trained and sweep_covers(run, steps, SWEEP_SIGMAS, SWEEP_V_MAX,
                                                              job.sweep_episodes)):
        cmds.append(["sweep", run, "--episodes", str(job.sweep_episodes), "--num-envs", str(num_envs),
                     "--out", os.path.join(run, "sweep.csv"), "--overwrite", "--no-progress"])
    return cmds


def job_seconds(run, method, cmds, total_steps, episodes, sea_states, job=JobParts()):
    """Roughly how long one job's commands ``cmds`` (``job_commands``) take on one core: the env
    steps left to train and the attack's fresh wind's at ``TRAIN_STEPS_PER_S``, the episodes that
    eval, attack and sweep play at ``sweep.EPISODES_PER_S``. An untrained run's stage-3
    snapshots count as one every ``snapshot_every`` steps of the budget (at most that many)."""
    steps = played = 0
    for cmd in cmds:
        if cmd[0] == "train":
            steps += total_steps - (trained_steps(run) if "--resume" in cmd else 0)
        elif cmd[0] == "eval":
            played += episodes * len(sea_states)
        elif cmd[0] == "sweep":
            played += job.sweep_episodes * len(SWEEP_SIGMAS) * len(SWEEP_V_MAX)
        elif "--snapshots" in cmd:
            count = len(snapshots(run)) or total_steps // TrainConfig.snapshot_every
            played += count * job.attack_episodes * len([w for w in expected_winds(method) if w in SNAPSHOT_WINDS])
        else:  # the final Team A's attack: the winds after --winds (up to --no-progress), else every one
            winds = cmd[cmd.index("--winds") + 1:cmd.index("--no-progress")] if "--winds" in cmd else expected_winds(method)
            played += job.attack_episodes * len(winds)
            steps += job.attack_steps if "fresh" in winds else 0
    return steps / TRAIN_STEPS_PER_S + played / EPISODES_PER_S


def start_line(jobs, todo, workers, seconds):
    """What ``reproduce`` will run: the jobs, those finished and left, and roughly how long the
    ones left take on ``workers`` cores (``seconds``: each one's ``job_seconds``)."""
    line = f"{len(jobs)} jobs, {len(jobs) - len(todo)} finished already, {len(todo)} to run on {workers} workers"
    if not todo:
        return line
    wall = max(sum(seconds) / min(workers, len(todo)), max(seconds))
    return (f"{line}, roughly {rough_duration(wall)} (a core trains about {TRAIN_STEPS_PER_S:,} env steps or plays "
            f"{EPISODES_PER_S} episodes a second); a line as each job ends")


def plan_jobs(methods, seeds, total_steps, episodes, sea_states, out, num_envs=64, critic_sees_clock=True,
              job=JobParts()):
    """Every job (method, seed, commands still needed) that ``reproduce`` runs and ``list_jobs``
    prints; seed-major, so an interrupted reproduction holds every method at the same seeds."""
    return [(m, s, job_commands(out, m, s, total_steps, episodes, sea_states, num_envs, critic_sees_clock, job))
            for s in range(seeds) for m in methods]


def job_line(cmds):
    """One job's commands as one shell line to run from the repository root, chained with
    ``&&``: the parts after train run only if it reached its budget (exit status 0; 130 when
    stopped)."""
    return " && ".join("python harlac.py " + shlex.join(cmd) for cmd in cmds)


def list_jobs(methods, seeds, total_steps, episodes, sea_states, out, num_envs=64, critic_sees_clock=True,
              job=JobParts()):
    """(lines, jobs): a shell line per job that is not finished (``job_line`` of ``plan_jobs``),
    and the number of jobs. A relative ``out`` stays relative when listed from the repository
    root (the lines then run in any checkout of it) and is made absolute otherwise."""
    if not os.path.isabs(out) and os.path.realpath(os.getcwd()) != os.path.realpath(ROOT):
        out = os.path.abspath(out)
    jobs = plan_jobs(methods, seeds, total_steps, episodes, sea_states, out, num_envs, critic_sees_clock, job)
    return [job_line(c) for _, _, c in jobs if c], len(jobs)


def run_job(run, cmds, stop, total_steps):
    """Run one job's commands in order, logging to RUN/reproduce.log; returns an error or None."""
    os.makedirs(run, exist_ok=True)
    with open(os.path.join(run, "reproduce.log"), "a") as log:
        for cmd in cmds:
            if stop["requested"]:
                return "not finished: interrupted"
            if cmd[0] != "train" and (steps := trained_steps(run)) < total_steps:
                return f"no {cmd[0]}: trained {steps:,} of {total_steps:,} steps"
            log.write(f"$ python harlac.py {' '.join(cmd)}\n")
            log.flush()
            rc = subprocess.run([sys.executable, HARLAC, *cmd], stdout=log, stderr=subprocess.STDOUT).returncode
            if rc == 130:  # the child was stopped by Ctrl-C (and saved): start no more jobs
                stop["requested"] = True
                return "not finished: interrupted"
            if rc:
                return f"`harlac.py {' '.join(cmd[:1])}` exited with {rc} (see {log.name})"
    return None


def timed(fn, *args):
    """fn(*args) and the seconds it took (a job's own wall time, beside the reproduction's)."""
    t0 = time.perf_counter()
    return fn(*args), time.perf_counter() - t0


def reproduce(methods, seeds, workers, total_steps, episodes, sea_states, out, num_envs=64, progress=True,
              critic_sees_clock=True, job=JobParts()):
    """Run every method x seed's job (skipping finished work), then summarise."""
    jobs = plan_jobs(methods, seeds, total_steps, episodes, sea_states, out, num_envs, critic_sees_clock, job)
    todo = [(m, s, c) for m, s, c in jobs if c]
    seconds = [job_seconds(run_dir(out, m, s), variant_parts(m)[0], c, total_steps, episodes, sea_states, job)
               for m, s, c in todo]
    print(start_line(jobs, todo, workers, seconds), flush=True)
    stop, failures, start = {"requested": False}, [], time.perf_counter()
    # A process started in the background by a shell has SIGINT ignored; take it back, so
    # that a Ctrl-C (or kill -INT) stops the reproduction and not only the current jobs.
    previous_handler = signal.signal(signal.SIGINT, signal.default_int_handler)
    bar = tqdm(total=len(todo), unit="job", disable=not progress)
    pool = ThreadPoolExecutor(max_workers=workers)
    try:
        futures = {pool.submit(timed, run_job, run_dir(out, m, s), c, stop, total_steps): (m, s) for m, s, c in todo}
        for fut in as_completed(futures):
            m, s = futures[fut]
            error, job_s = fut.result()
            bar.update()
            bar.write(f"{m} seed {s}: {'done' if error is None else error} "
                      f"(the job {job_s / 60:.1f} min; {(time.perf_counter() - start) / 60:.1f} min since the start)")
            if error:
                failures.append((m, s, error))
    except KeyboardInterrupt:
        stop["requested"] = True  # the children got the same Ctrl-C: train saves and stops
        pool.shutdown(wait=True, cancel_futures=True)
        bar.close()
        print("interrupted: run the same command again to continue where it stopped", file=sys.stderr)
        raise
    finally:
        signal.signal(signal.SIGINT, previous_handler)
    pool.shutdown()
    bar.close()
    rows = write_summary(out, methods, seeds, sea_states, total_steps, episodes, job)
    print(format_summary(rows))
    print(f"wrote {os.path.join(out, 'summary.csv')}; {(time.perf_counter() - start) / 60:.1f} min")
    if failures:
        raise RuntimeError(f"{len(failures)} job(s) failed: " + "; ".join(f"{m} seed {s}: {e}" for m, s, e in failures))
    return rows


def write_summary(out, methods, seeds, sea_states, total_steps, episodes, job=JobParts()):
    """OUT/summary.csv from the finished runs (``summary.summarize``, their attacks where
    ``job`` attacked them) and, where it swept them, OUT/sweep.csv (``summary.merge_sweeps``);
    the rows of methods not asked for stay in both files (``reproduce --methods harl-ac-gust``
    adds a method's rows beside the reproduction's). Returns the summary rows."""
    attack = (ATTACK_SIGMA, job.attack_episodes, job.attack_steps) if "attack" in job.parts else None
    rows = summarize(out, methods, seeds, sea_states, total_steps, episodes, attack)
    path = os.path.join(out, "summary.csv")
    write_csv(path, SUMMARY_KEYS, merged(others(path, methods), rows))
    if "sweep" in job.parts:
        path = os.path.join(out, "sweep.csv")
        kept = others(path, methods)
        if merge_sweeps(out, methods, seeds, path) and kept:
            write_csv(path, SWEEP_KEYS, merged(kept, read_csv(path)))
    return rows


def others(path, methods):
    """The rows of the CSV at ``path`` (none if there is no file) whose method is not in ``methods``."""
    return [r for r in read_csv(path) if r["method"] not in methods] if os.path.exists(path) else []


def merged(kept, rows):
    """``kept`` and ``rows`` in ``task.NAMED``'s order of methods (each method's rows in their own
    order), so that the file is the same whichever methods were summarised last."""
    return sorted(kept + rows, key=lambda r: NAMED.index(r["method"]) if r["method"] in NAMED else len(NAMED))


# ----------------------------------------------------------------- the command line
def command(argv):
    """`python harlac.py reproduce`: Sec. 5 comparison, every method x seed, then summary.csv."""
    import argparse

    from flags import ROUND_UP, Parser, add_eval_flags, count, key_value, show_progress
    from task import KIT_VARIANTS, METHODS, NAMED, VARIANTS
    parser = Parser(prog="harlac.py reproduce", description="Train, evaluate, attack and sweep "
                    "every method x seed (each job ordinary train / eval / attack / sweep commands, "
                    "in worker processes), then write OUT/summary.csv and OUT/sweep.csv: median, "
                    "mean and 95% CI over seeds (percentile "
                    "bootstrap for the rates, Student t for the stage-transition steps) beside the "
                    "paper's numbers. Finished jobs are skipped: rerun it to continue, or run the "
                    "jobs elsewhere with --list-jobs.")
    parser.add_argument("--methods", nargs="+", choices=NAMED, default=list(VARIANTS), metavar="METHOD",
                        help=f"methods to train: the paper's three ({', '.join(METHODS)}) and the 2 x 2 ablation's "
                             "other cells (harl-ac-fixed-sigma: the learned wind at Table 1's fixed sigma; "
                             "dr-bidirectional-sigma: DR's wind under HARL-AC's bidirectional sigma rule) "
                             "(default: these five); or a kit variant, not the paper's: "
                             + ", ".join(KIT_VARIANTS) + " (task.KIT_VARIANTS)")
    parser.add_argument("--seeds", type=count, default=5, help="seeds 0..K-1 per method (default 5)")
    parser.add_argument("--workers", type=count, default=2,
                        help="jobs run at once; one core each (default 2; --list-jobs leaves it to you)")
    parser.add_argument("--total-steps", type=count, default=TrainConfig.total_steps,
                        help=f"training budget per run (default {TrainConfig.total_steps:,}, as `train`)")
    add_eval_flags(parser)
    parser.add_argument("--num-envs", type=count, default=TrainConfig.num_envs,
                        help=f"scenes per run, for new runs and eval (default {TrainConfig.num_envs})")
    parser.add_argument("--out", default="results", help="folder of the run folders <method>-seed<k> "
                        "and summary.csv (default results)")
    parser.add_argument("--critic-sees-clock", action=argparse.BooleanOptionalAction, default=True,
                        help="the runs' critics read the episode clock, as `train` does by default; "
                             "--no-critic-sees-clock trains (and accepts) runs with the paper's 60-D and 19-D "
                             "critics (default: True)")
    parser.add_argument("--wind-happo", nargs="+", type=key_value, default=None, metavar="KEY=VALUE",
                        help="harl-ac's wind agents' settings, as `train --wind-happo` (default: train's, members=3); "
                             "members=1 trains (and accepts) the paper's single wind agent. The keys: "
                             f"{', '.join(HAPPO_KEYS)}")
    parser.add_argument("--parts", nargs="+", choices=PARTS, default=list(PARTS),
                        help="what each job runs, in this order: train, eval at --sea-states, attack of the final "
                             f"Team A at sigma {ATTACK_SIGMA:g}, sweep over sigma x V_max (default: all)")
    parser.add_argument("--attack-steps", type=count, default=FRESH_STEPS,
                        help=f"env steps of the attack's fresh wind (default {FRESH_STEPS:,})")
    parser.add_argument("--attack-episodes", type=count, default=ATTACK_EPISODES,
                        help=f"attack episodes per wind (default {ATTACK_EPISODES}); {ROUND_UP}")
    parser.add_argument("--sweep-episodes", type=count, default=SWEEP_EPISODES,
                        help=f"sweep episodes per grid point (default {SWEEP_EPISODES}); {ROUND_UP}")
    parser.add_argument("--summarize-only", action="store_true",
                        help="run nothing; aggregate the run folders that exist into summary.csv (those trained "
                             "to --total-steps and evaluated with --episodes at --sea-states; the attack rows of "
                             "those attacked as --parts says) and their sweep.csv files into OUT/sweep.csv")
    parser.add_argument("--markdown", action="store_true",
                        help="with --summarize-only: print the summary as Markdown tables (as RESULTS.md shows them)")
    parser.add_argument("--list-jobs", action="store_true",
                        help="run nothing; print each job these flags would run as one shell line (train && eval "
                             "&& attack && sweep of one method x seed, to run from the repository root), e.g. for "
                             "`parallel` or a SLURM array; finished jobs are not listed and a partly trained one is listed with "
                             "what it still needs (train --resume), so list again after an interruption; "
                             "then --summarize-only with the same flags")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if args.markdown and not args.summarize_only:
        parser.error("--markdown goes with --summarize-only.")
    if args.list_jobs and args.summarize_only:
        parser.error("--list-jobs and --summarize-only both run nothing: give one of them.")
    try:
        job = JobParts(tuple(args.parts), args.attack_steps, args.attack_episodes, args.sweep_episodes,
                       None if args.wind_happo is None else tuple(args.wind_happo))
    except ValueError as e:
        parser.error(str(e))
    if args.list_jobs:
        try:
            lines, jobs = list_jobs(args.methods, args.seeds, args.total_steps, args.episodes,
                                              args.sea_states, args.out, args.num_envs, args.critic_sees_clock, job)
        except ValueError as e:
            print(f"harlac.py reproduce: {e}", file=sys.stderr)
            return 1
        for line in lines:
            print(line)
        print(f"{len(lines)} of {jobs} jobs listed ({jobs - len(lines)} finished already); when they are done: "
              "`python harlac.py reproduce --summarize-only` with the same flags", file=sys.stderr)
        return 0
    if args.summarize_only:
        import summary

        if not os.path.isdir(args.out):
            parser.error(f"--out {args.out}: no such folder of run folders to summarise")
        rows = write_summary(args.out, args.methods, args.seeds, args.sea_states, args.total_steps,
                                       args.episodes, job)
        print(summary.summary_markdown(rows) if args.markdown else summary.format_summary(rows))
        return 0
    try:
        reproduce(args.methods, args.seeds, args.workers, args.total_steps, args.episodes,
                            args.sea_states, args.out, args.num_envs, progress=show_progress(args),
                            critic_sees_clock=args.critic_sees_clock, job=job)
    except (RuntimeError, ValueError) as e:
        print(f"harlac.py reproduce: {e}", file=sys.stderr)
        return 1
    return 0
