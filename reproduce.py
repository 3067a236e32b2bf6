"""Sec. 5.1-5.2: the multi-seed reproduction of the paper's comparison, and its statistics.

``python harlac.py reproduce`` trains every method x seed and evaluates each run; every job
is an ordinary ``harlac.py train`` / ``harlac.py eval`` command, run in worker processes.
A rerun skips what is finished (a trained run's checkpoint has reached the step budget and
its eval.csv covers the sea states and episodes asked for) and resumes what is not, so an
interrupted reproduction continues where it stopped. Then ``summarize`` aggregates the runs
into ``summary.csv``: per method and sea state the median, mean and 95% confidence interval
over seeds of the success, crash and timeout rates; per method the stage-transition steps
(Sec. 4.3: "a stage being progressed and never retreated to") and the final training rates.

| symbol                         | code name              |
|--------------------------------|------------------------|
| mean +- t_{0.975, n-1} s / sqrt(n) | ``mean_ci``        |
| t_{0.975, nu} (Student)        | ``t_quantile``         |
| transition step of stage k -> k+1 | ``final_transition_steps`` |
"""

import functools
import json
import math
import os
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
SUMMARY_KEYS = ("method", "kind", "key", "metric", "n", "median", "mean", "ci_low", "ci_high", "paper")
HARLAC = os.path.join(os.path.dirname(os.path.abspath(__file__)), "harlac.py")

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
    """Mean and the two-sided t confidence interval of the mean: (mean, low, high).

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
                         "move it away or give reproduce another --out (runs trained before the critics read the "
                         "clock need --no-critic-sees-clock).")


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
    # Seed-major order: an interrupted reproduction holds every method at the same seeds.
    jobs = [(m, s, job_commands(out, m, s, total_steps, episodes, sea_states, num_envs, critic_sees_clock))
            for s in range(seeds) for m in methods]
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
    x = [v for v in values if np.isfinite(v)]
    mean, lo, hi = mean_ci(x)
    return {"method": method, "kind": kind, "key": key, "metric": metric, "n": len(x),
            "median": float(np.median(x)) if x else math.nan, "mean": mean, "ci_low": lo, "ci_high": hi,
            "paper": paper}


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
    """The summary as the README's Markdown tables: eval success, crash and timeout per
    sea state (mean over seeds, with the 95% CI of the success where n > 1), the final
    training rates, and the stage transitions each method kept; the paper's beside ours."""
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

    lines = ["| method (runs) | " + " | ".join(f"sea state {k}" for k in states) + " |",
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
    """The summary as text: ours (median; mean [95% CI], n runs) beside the paper's number."""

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

    lines = ["rates in %: median; mean [95% CI] over seeds (n runs) | the paper's number (Sec. 5.1-5.2)"]
    for r in rows:
        text = steps(r) if r["kind"] == "transition" else pct(r)
        key = f"sea state {r['key']}" if r["kind"] == "eval" else r["key"]
        lines.append(f"{r['method']:>12} {r['kind']:>10} {key:>12} {r['metric']:>8}: {text}")
    return "\n".join(lines)
