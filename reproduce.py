"""Sec. 5.1-5.2: the multi-seed reproduction of the paper's comparison, and its statistics.

``python harlac.py reproduce`` trains every method x seed and evaluates each run; every job
is an ordinary ``harlac.py train`` / ``harlac.py eval`` command, run in worker processes
(``reproduce --list-jobs`` prints the same jobs as shell lines, for other machines).
A rerun skips what is finished (a trained run's checkpoint has reached the step budget and
its eval.csv covers the sea states and episodes asked for) and resumes what is not, so an
interrupted reproduction continues where it stopped. Then ``summarize`` aggregates the runs
into ``summary.csv``: per method and sea state the median, mean and 95% confidence interval
over seeds of the success, crash and timeout rates (percentile bootstrap: it stays inside
[0, 1]); per method the stage-transition steps (Sec. 4.3: "a stage being progressed and
never retreated to", with a Student t interval) and the final training rates.

| symbol                                            | code name                          |
|---------------------------------------------------|------------------------------------|
| 2.5 / 97.5 percentiles of B resampled means       | ``bootstrap_ci`` (rates)           |
| mean +- t_{0.975, n-1} s / sqrt(n)                | ``mean_ci`` (transition steps)     |
| t_{0.975, nu} (Student)                           | ``t_quantile``                     |
| transition step of stage k -> k+1                 | ``final_transition_steps``         |
"""

import functools
import json
import math
import os
import shlex
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed

import numpy as np
from tqdm import tqdm

from config import TrainConfig, train_config_from_json
from runs import config_to_json, read_config_dict, read_csv, trained_steps, write_csv

METRICS = ("success", "crash", "timeout")
SUMMARY_KEYS = ("method", "kind", "key", "metric", "n", "median", "mean", "ci_low", "ci_high", "ci", "paper")
ROOT = os.path.dirname(os.path.abspath(__file__))
HARLAC = os.path.join(ROOT, "harlac.py")
BOOTSTRAP_RESAMPLES = 10_000

# Sec. 5.1-5.2, as the paper states them. Eval success in %: sea states 7/8/10 are medians
# over runs; 0/4/5 are the in-distribution success rates of the text ("97.5% vs 95.4%, ...").
# Transitions: mean env step in millions, of a 250 M budget. Training: settled success, %.
PAPER_EVAL_SUCCESS = {"harl-ac": {0: 97.5, 4: 96.3, 5: 94.0, 7: 83.2, 8: 79.3, 10: 60.0},
                      "dr": {0: 95.4, 4: 95.9, 5: 94.3, 7: 82.6, 8: 65.4, 10: 45.9},
                      "baseline-ss4": {0: 81.9}}
PAPER_TRANSITIONS_M = {"harl-ac": (37.0, 93.0, 108.0), "dr": (38.0, 94.0, 114.0)}
PAPER_TOTAL_STEPS = 250_000_000
PAPER_TRAIN_SUCCESS = {"harl-ac": 90.8, "dr": 94.3, "baseline-ss4": 91.0}


# ----------------------------------------------------------------- statistics
@functools.lru_cache(maxsize=None)
def t_quantile(p, df):
    """Student's t quantile t_{p, df} (p > 0.5): bisection on the CDF, whose integral of the
    density from 0 is taken with Simpson's rule on 4000 intervals (error well below 1e-8)."""
    log_c = math.lgamma((df + 1) / 2) - math.lgamma(df / 2) - 0.5 * math.log(df * math.pi)

    def cdf(t):
        x = np.linspace(0.0, t, 4001)
        f = np.exp(log_c - (df + 1) / 2 * np.log1p(x**2 / df))
        h = t / 4000
        return 0.5 + h / 3 * (f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum())

    lo, hi = 0.0, 1.0
    while cdf(hi) < p:
        hi *= 2
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if cdf(mid) < p else (lo, mid)
    return (lo + hi) / 2


def mean_ci(values, level=0.95):
    """Mean and the two-sided Student t confidence interval of the mean: (mean, low, high),
    mean +- t_{(1 + level) / 2, n - 1} s / sqrt(n). For quantities without bounds (the
    transition steps); a rate's interval is ``bootstrap_ci``, which cannot leave [0, 1].

    With one value the interval is undefined (NaN); with none, everything is NaN.
    """
    x = np.asarray([v for v in values if np.isfinite(v)], dtype=float)
    if len(x) == 0:
        return math.nan, math.nan, math.nan
    m = float(x.mean())
    if len(x) < 2:
        return m, math.nan, math.nan
    half = t_quantile(0.5 + level / 2, len(x) - 1) * float(x.std(ddof=1)) / math.sqrt(len(x))
    return m, m - half, m + half


@functools.lru_cache(maxsize=None)
def resample_counts(n, resamples, seed):
    """(resamples, n): how often each of n values is drawn in each bootstrap resample of n
    draws with replacement, by a seeded numpy Generator (drawn once per n, resamples, seed)."""
    idx = np.random.default_rng(seed).integers(0, n, size=(resamples, n))
    counts = np.zeros((resamples, n))
    np.add.at(counts, (np.arange(resamples)[:, None], idx), 1.0)
    counts.flags.writeable = False
    return counts


def bootstrap_ci(values, level=0.95, resamples=BOOTSTRAP_RESAMPLES, seed=0):
    """Mean and the percentile-bootstrap confidence interval of the mean over seeds:
    (mean, low, high).

    Of the n finite values x_1..x_n, draw B = ``resamples`` resamples of n values with
    replacement (seeded: the same values give the same interval), take each one's mean
    m*_b = (1/n) sum_i c_{b,i} x_i (c_{b,i}: how often x_i was drawn), and return the
    (1 - level)/2 and (1 + level)/2 quantiles of m*_1..m*_B (linear interpolation). Every
    m*_b lies in [min x, max x], so does the interval (both clipped there against rounding):
    a rate's interval stays inside [0, 1], unlike mean +- t s / sqrt(n). With few seeds it is
    narrower than the t interval (it under-covers: for n = 2 it is [min x, max x]). One value
    gives a NaN interval (one seed says nothing of the spread over seeds); none, all NaN.
    """
    x = np.asarray([v for v in values if np.isfinite(v)], dtype=float)
    if len(x) == 0:
        return math.nan, math.nan, math.nan
    m = float(np.clip(x.mean(), x.min(), x.max()))
    if len(x) < 2:
        return m, math.nan, math.nan
    means = resample_counts(len(x), resamples, seed) @ x / len(x)
    lo, hi = np.clip(np.quantile(means, [(1 - level) / 2, (1 + level) / 2]), x.min(), x.max())
    return m, float(lo), float(hi)


def final_transition_steps(transitions):
    """Sec. 4.3: the env step at which each stage k + 1 (k = 0, 1, 2) was entered for good,
    i.e. the last k -> k + 1 transition after which the run never went below k + 1.

    ``transitions``: rows of transitions.csv (dicts with from_stage, to_stage, env_step)
    in order. Returns three env steps, NaN where the run did not keep the stage.
    """
    out = []
    for target in (1, 2, 3):
        step = math.nan
        for r in transitions:
            frm, to = int(r["from_stage"]), int(r["to_stage"])
            if frm == target - 1 and to == target:
                step = float(r["env_step"])
            elif to < target:
                step = math.nan  # retreated below the target: not kept
        out.append(step)
    return out


# ----------------------------------------------------------------- run folders
def run_dir(out, method, seed):
    return os.path.join(out, f"{method}-seed{seed}")


def eval_covers(run, steps, sea_states, episodes):
    """Whether the run's eval.csv evaluated its checkpoint of ``steps`` env steps (its
    current one, ``trained_steps``) at every asked sea state with at least ``episodes``."""
    path = os.path.join(run, "eval.csv")
    if not os.path.exists(path):
        return False
    rows = read_csv(path)
    have = {int(r["sea_state"]): int(r["episodes"]) for r in rows if r.get("checkpoint_step") == str(steps)}
    return all(have.get(s, 0) >= episodes for s in sea_states)


def check_run_config(run, method, seed, num_envs, critic_sees_clock=True):
    """A run folder that exists must hold the run asked for (same config but the budget)."""
    path = os.path.join(run, "config.json")
    if not os.path.exists(path):
        return
    # resolved as train --resume reads it: an older file's missing keys get their old meaning
    saved = json.loads(config_to_json(train_config_from_json(read_config_dict(run), path)))
    want = json.loads(config_to_json(TrainConfig(method=method, seed=seed, num_envs=num_envs, out=run,
                                                 critic_sees_clock=critic_sees_clock)))
    differ = sorted(k for k in want if k not in ("out", "total_steps") and saved.get(k) != want[k])
    if differ:
        raise ValueError(f"{run} holds a run with another config ({', '.join(differ)} differ from a default "
                         f"`train --method {method} --seed {seed} --num-envs {num_envs} {clock_flag(critic_sees_clock)}`): "
                         "move it away or give reproduce another --out.")


def clock_flag(critic_sees_clock):
    return "--critic-sees-clock" if critic_sees_clock else "--no-critic-sees-clock"


def job_commands(out, method, seed, total_steps, episodes, sea_states, num_envs=64, critic_sees_clock=True):
    """The ``harlac.py`` commands still needed for one method x seed (maybe none)."""
    run, cmds = run_dir(out, method, seed), []
    check_run_config(run, method, seed, num_envs, critic_sees_clock)
    steps = trained_steps(run)
    if steps < total_steps:
        if steps:
            cmds.append(["train", "--resume", run, "--total-steps", str(total_steps), "--no-progress"])
        else:  # nothing trained worth keeping (at most a few iterations before a first checkpoint)
            cmds.append(["train", "--method", method, "--seed", str(seed), "--total-steps", str(total_steps),
                         "--num-envs", str(num_envs), clock_flag(critic_sees_clock), "--out", run, "--overwrite",
                         "--no-progress"])
    if cmds or not eval_covers(run, steps, sea_states, episodes):
        cmds.append(["eval", run, "--episodes", str(episodes), "--num-envs", str(num_envs), "--no-progress",
                     "--sea-states", *map(str, sea_states)])
    return cmds


def plan_jobs(methods, seeds, total_steps, episodes, sea_states, out, num_envs=64, critic_sees_clock=True):
    """Every job (method, seed, commands still needed) that ``reproduce`` runs and ``list_jobs``
    prints; seed-major, so an interrupted reproduction holds every method at the same seeds."""
    return [(m, s, job_commands(out, m, s, total_steps, episodes, sea_states, num_envs, critic_sees_clock))
            for s in range(seeds) for m in methods]


def job_line(cmds):
    """One job's commands as one shell line to run from the repository root, chained with
    ``&&``: eval runs only if train reached its budget (exit status 0; 130 when stopped)."""
    return " && ".join("python harlac.py " + shlex.join(cmd) for cmd in cmds)


def list_jobs(methods, seeds, total_steps, episodes, sea_states, out, num_envs=64, critic_sees_clock=True):
    """(lines, jobs): a shell line per job that is not finished (``job_line`` of ``plan_jobs``),
    and the number of jobs. A relative ``out`` stays relative when listed from the repository
    root (the lines then run in any checkout of it) and is made absolute otherwise."""
    if not os.path.isabs(out) and os.path.realpath(os.getcwd()) != os.path.realpath(ROOT):
        out = os.path.abspath(out)
    jobs = plan_jobs(methods, seeds, total_steps, episodes, sea_states, out, num_envs, critic_sees_clock)
    return [job_line(c) for _, _, c in jobs if c], len(jobs)


def run_job(run, cmds, stop, total_steps):
    """Run one job's commands in order, logging to RUN/reproduce.log; returns an error or None."""
    os.makedirs(run, exist_ok=True)
    with open(os.path.join(run, "reproduce.log"), "a") as log:
        for cmd in cmds:
            if stop["requested"]:
                return "not finished: interrupted"
            if cmd[0] == "eval" and (steps := trained_steps(run)) < total_steps:
                return f"not evaluated: trained {steps:,} of {total_steps:,} steps"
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
              critic_sees_clock=True):
    """Train and evaluate every method x seed (skipping finished work), then summarise."""
    jobs = plan_jobs(methods, seeds, total_steps, episodes, sea_states, out, num_envs, critic_sees_clock)
    todo = [(m, s, c) for m, s, c in jobs if c]
    print(f"{len(jobs)} jobs, {len(jobs) - len(todo)} finished already, {len(todo)} to run on {workers} workers")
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
    rows = summarize(out, methods, seeds, sea_states, total_steps, episodes)
    write_csv(os.path.join(out, "summary.csv"), SUMMARY_KEYS, rows)
    print(format_summary(rows))
    print(f"wrote {os.path.join(out, 'summary.csv')}; {(time.perf_counter() - start) / 60:.1f} min")
    if failures:
        raise RuntimeError(f"{len(failures)} job(s) failed: " + "; ".join(f"{m} seed {s}: {e}" for m, s, e in failures))
    return rows


# ----------------------------------------------------------------- aggregation
def stats_row(method, kind, key, metric, values, paper=math.nan):
    """One summary.csv row; ``ci`` names the interval: t for transition steps, bootstrap for rates."""
    x = [v for v in values if np.isfinite(v)]
    ci = "t" if kind == "transition" else "bootstrap"
    mean, lo, hi = (mean_ci if ci == "t" else bootstrap_ci)(x)
    return {"method": method, "kind": kind, "key": key, "metric": metric, "n": len(x),
            "median": float(np.median(x)) if x else math.nan, "mean": mean, "ci_low": lo, "ci_high": hi,
            "ci": ci, "paper": paper}


def complete_runs(out, method, seeds, sea_states, total_steps=None, episodes=1):
    """The run folders of a method that are trained (to ``total_steps``, if given) and
    evaluated on their last checkpoint at the sea states; and the others, with the reason."""
    complete, left_out = [], []
    for s in range(seeds):
        run = run_dir(out, method, s)
        if not os.path.exists(os.path.join(run, "checkpoint.pt")):
            continue
        steps = trained_steps(run)
        if total_steps and steps < total_steps:
            left_out.append((run, f"trained {steps:,} of {total_steps:,} steps"))
        elif not eval_covers(run, steps, sea_states, episodes):
            left_out.append((run, "not evaluated on its last checkpoint at every sea state"))
        else:
            complete.append(run)
    return complete, left_out


def summarize(out, methods, seeds, sea_states, total_steps=None, episodes=1):
    """summary.csv rows from the complete run folders OUT/<method>-seed<k> (``complete_runs``;
    the others are named on stderr).

    kind ``eval``: key = sea state, metric success / crash / timeout, rates in [0, 1];
    kind ``transition``: key 0->1, 1->2, 2->3, metric env_step (runs that kept the stage);
    kind ``train``: key final, the rates over the last 512 training episodes.
    ``paper`` is the paper's number in the same units, where it gives one.
    """
    rows = []
    for m in methods:
        runs, left_out = complete_runs(out, m, seeds, sea_states, total_steps, episodes)
        for run, why in left_out:
            print(f"left out of the summary: {run}: {why}", file=sys.stderr)
        evals = [read_csv(os.path.join(r, "eval.csv")) for r in runs]
        for s in sea_states:
            for metric in METRICS:
                values = [float(r[metric]) for e in evals for r in e if int(r["sea_state"]) == s]
                paper = PAPER_EVAL_SUCCESS.get(m, {}).get(s, math.nan) / 100 if metric == "success" else math.nan
                rows.append(stats_row(m, "eval", str(s), metric, values, paper))
        trans = [final_transition_steps(read_csv(os.path.join(r, "transitions.csv")))
                 for r in runs if os.path.exists(os.path.join(r, "transitions.csv"))]
        for k in range(3 if m != "baseline-ss4" else 0):  # Baseline SS4 has no curriculum
            paper = PAPER_TRANSITIONS_M[m][k] * 1e6 if m in PAPER_TRANSITIONS_M else math.nan
            rows.append(stats_row(m, "transition", f"{k}->{k + 1}", "env_step", [t[k] for t in trans], paper))
        finals = [read_csv(os.path.join(r, "progress.csv"))[-1] for r in runs]
        for metric in METRICS:
            paper = PAPER_TRAIN_SUCCESS.get(m, math.nan) / 100 if metric == "success" else math.nan
            rows.append(stats_row(m, "train", "final", metric, [float(f[metric]) for f in finals], paper))
    return rows


def summary_markdown(rows):
    """The summary as the README's Markdown tables, under a line that says what they hold: eval
    success (95% bootstrap CI where n > 1), crash and timeout per sea state, the final training
    rates, and the stage transitions each method kept; the paper's beside ours."""
    by = {(r["method"], r["kind"], r["key"], r["metric"]): r for r in rows}
    methods = list(dict.fromkeys(r["method"] for r in rows))
    states = list(dict.fromkeys(r["key"] for r in rows if r["kind"] == "eval"))

    def pct(r, ci=False):
        if not r["n"]:
            return "-"
        text = f"{100 * r['mean']:.1f}"
        return text + (f" [{100 * r['ci_low']:.1f}, {100 * r['ci_high']:.1f}]" if ci and r["n"] > 1 else "")

    def paper(r):
        return f"{100 * r['paper']:.1f}" if np.isfinite(r["paper"]) else "-"

    lines = [f"Success [95% CI: percentile bootstrap over seeds, {BOOTSTRAP_RESAMPLES:,} resamples] / crash / "
             "timeout, mean over seeds, %; transitions: mean env step of the runs that kept the stage.", "",
             "| method (runs) | " + " | ".join(f"sea state {k}" for k in states) + " |",
             "|---|" + "---|" * len(states)]
    for m in methods:
        n = by[(m, "eval", states[0], "success")]["n"]
        cells = [" / ".join(pct(by[(m, "eval", k, metric)], metric == "success") for metric in METRICS)
                 for k in states]
        lines.append(f"| {m} ({n}) | " + " | ".join(cells) + " |")
        lines.append(f"| paper, {m} | " + " | ".join(paper(by[(m, "eval", k, "success")]) for k in states) + " |")
    lines += ["", "| method (runs) | training, last 512 episodes | paper (success) | 0->1 | 1->2 | 2->3 |",
              "|---|---|---|---|---|---|"]
    for m in methods:
        final = [by[(m, "train", "final", metric)] for metric in METRICS]
        cells = []
        for k in ("0->1", "1->2", "2->3"):
            r = by.get((m, "transition", k, "env_step"))
            if r is None:
                cells.append("no curriculum")
                continue
            ours = f"{r['mean'] / 1e6:.2f} M (kept by {r['n']})" if r["n"] else "kept by none"
            cells.append(ours + (f"; paper {r['paper'] / 1e6:.0f} M" if np.isfinite(r["paper"]) else ""))
        lines.append(f"| {m} ({final[0]['n']}) | " + " / ".join(pct(r) for r in final)
                     + f" | {paper(final[0])} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def format_summary(rows):
    """The summary as text: ours (median; mean [95% CI], n runs) beside the paper's number;
    the rates' CI is ``bootstrap_ci``, the transition steps' ``mean_ci`` (Student t)."""

    def pct(r):
        ci = "" if not np.isfinite(r["ci_low"]) else f" [{100 * r['ci_low']:.1f}, {100 * r['ci_high']:.1f}]"
        paper = f"{100 * r['paper']:.1f}" if np.isfinite(r["paper"]) else "-"
        return f"{100 * r['median']:6.1f}; {100 * r['mean']:5.1f}{ci} (n={r['n']}) | paper {paper}"

    def steps(r):
        if not r["n"]:
            return "not kept by any run" + (f" | paper {r['paper'] / 1e6:.0f} M" if np.isfinite(r["paper"]) else "")
        ci = "" if not np.isfinite(r["ci_low"]) else f" [{r['ci_low'] / 1e6:.2f}, {r['ci_high'] / 1e6:.2f}]"
        paper = f"{r['paper'] / 1e6:.0f} M of {PAPER_TOTAL_STEPS / 1e6:.0f} M" if np.isfinite(r["paper"]) else "-"
        return f"mean {r['mean'] / 1e6:.2f} M{ci} (n={r['n']}) | paper {paper}"

    lines = ["rates in %: median; mean [95% CI, percentile bootstrap] over seeds (n runs) | the paper's number "
             "(Sec. 5.1-5.2); transition steps: mean [95% CI, Student t]"]
    for r in rows:
        text = steps(r) if r["kind"] == "transition" else pct(r)
        key = f"sea state {r['key']}" if r["kind"] == "eval" else r["key"]
        lines.append(f"{r['method']:>12} {r['kind']:>10} {key:>12} {r['metric']:>8}: {text}")
    return "\n".join(lines)
