"""Sec. 5.1-5.2: the reproduction command and its statistics."""

import csv
import json
import importlib
import math
import os
import shlex
import statistics
import subprocess
import sys

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

import adversary
import attack
import attack_rows
import config
import flags
import harlac
import reproduce
import runs
import summary
import sweep


@pytest.mark.parametrize("df, want", [(1, 12.7062), (2, 4.3027), (4, 2.7764), (9, 2.2622), (30, 2.0423),
                                      (10_000, 1.9602)])
def test_t_quantile_matches_the_printed_table(df, want):
    """Student's t_{0.975, df} as printed in every statistics table (4 decimals)."""
    assert summary.t_quantile(0.975, df) == pytest.approx(want, abs=6e-5)


def reference_bootstrap(x, level=0.95, resamples=10_000, seed=0):
    """The docstring's percentile bootstrap written out: resample indices, means, quantiles."""
    x = np.asarray(x, dtype=float)
    idx = np.random.default_rng(seed).integers(0, len(x), size=(resamples, len(x)))
    return tuple(np.quantile(x[idx].mean(axis=1), [(1 - level) / 2, (1 + level) / 2]))


def test_bootstrap_ci_is_the_percentile_bootstrap_of_its_docstring():
    """x = 0.80, 0.90, 1.00: the mean 0.9 and the 2.5 / 97.5 percentiles of 10,000 resampled
    means; with two values the interval is [min, max]; one value gives no interval (NaN)."""
    mean, lo, hi = summary.bootstrap_ci([0.8, 0.9, 1.0])
    assert mean == pytest.approx(0.9)
    assert (lo, hi) == pytest.approx(reference_bootstrap([0.8, 0.9, 1.0]), abs=1e-12)
    assert 0.8 <= lo < 0.9 < hi <= 1.0
    assert summary.bootstrap_ci([0.2, 0.4, math.nan]) == pytest.approx((0.3, 0.2, 0.4))
    assert summary.bootstrap_ci([0.5])[0] == 0.5 and math.isnan(summary.bootstrap_ci([0.5])[1])
    assert all(math.isnan(v) for v in summary.bootstrap_ci([]))
    # where the t interval of a rate runs past 1, the bootstrap's stays inside [0, 1]
    rates = [1.0, 1.0, 0.999, 0.62, 0.98]
    assert summary.mean_ci(rates)[2] > 1 and summary.bootstrap_ci(rates)[2] <= 1


RATES = st.lists(st.floats(0, 1, allow_nan=False), min_size=2, max_size=12)


@settings(max_examples=60, deadline=None)
@given(RATES)
def test_bootstrap_ci_holds_the_mean_within_the_values(values):
    """The interval contains the mean and lies within [min, max] of the values, so inside
    [0, 1] for rates; the same values give the same interval."""
    mean, lo, hi = summary.bootstrap_ci(values)
    assert min(values) <= lo <= mean <= hi <= max(values)
    assert summary.bootstrap_ci(list(values)) == (mean, lo, hi)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=2, max_size=12), st.integers(0, 2**32 - 1))
def test_bootstrap_ci_is_deterministic_for_any_values_and_seed(values, seed):
    first = summary.bootstrap_ci(values, seed=seed, resamples=500)
    assert summary.bootstrap_ci(values, seed=seed, resamples=500) == first
    assert min(values) <= first[1] <= first[0] <= first[2] <= max(values)


def test_bootstrap_difference_ci_is_the_two_group_bootstrap_of_its_docstring():
    """HARL-AC-like 0.9 / 0.8 / 0.95 against DR-like 0.7 / 0.75: each group resampled on its own
    (seeds 0 and 1), the 2.5 / 97.5 percentiles of the differences of the means."""
    a, b = [0.9, 0.8, 0.95], [0.7, 0.75]
    d, lo, hi = summary.bootstrap_difference_ci(a, b)
    ia = np.random.default_rng(0).integers(0, 3, size=(10_000, 3))
    ib = np.random.default_rng(1).integers(0, 2, size=(10_000, 2))
    diffs = np.asarray(a)[ia].mean(axis=1) - np.asarray(b)[ib].mean(axis=1)
    assert d == pytest.approx(np.mean(a) - np.mean(b))
    assert (lo, hi) == pytest.approx(tuple(np.quantile(diffs, [0.025, 0.975])), abs=1e-12)
    assert summary.bootstrap_difference_ci([0.4, 0.4, 0.4], [0.1, 0.1]) == pytest.approx((0.3, 0.3, 0.3))
    assert math.isnan(summary.bootstrap_difference_ci([0.5], [0.1, 0.2])[1])
    assert all(math.isnan(v) for v in summary.bootstrap_difference_ci([], [0.1, 0.2]))


@settings(max_examples=40, deadline=None)
@given(RATES, RATES, st.floats(-1, 1))
def test_bootstrap_difference_ci_stays_in_its_bounds_and_moves_with_a_shift(a, b, c):
    d, lo, hi = summary.bootstrap_difference_ci(a, b, resamples=500)
    assert min(a) - max(b) - 1e-12 <= lo <= hi <= max(a) - min(b) + 1e-12
    d2, lo2, hi2 = summary.bootstrap_difference_ci(a, [v + c for v in b], resamples=500)
    assert (d2, lo2, hi2) == pytest.approx((d - c, lo - c, hi - c), abs=1e-9)


def test_permutation_p_by_hand():
    """[1, 2] against [3, 4]: of the 6 splits of {1, 2, 3, 4} into pairs, the differences of the
    means are -2, -1, 0, 0, 1, 2, and two reach |2|: p = 1/3. Five runs wholly above five others
    reach the floor 2 / C(10, 5) = 2 / 252; equal groups give 1."""
    assert summary.permutation_p([1, 2], [3, 4]) == pytest.approx(1 / 3)
    assert summary.permutation_p([0.9, 0.92, 0.95, 0.97, 0.99], [0.6, 0.7, 0.8, 0.85, 0.88]) == pytest.approx(2 / 252)
    assert summary.permutation_p([0.5, 0.5, 0.5], [0.5, 0.5]) == 1.0
    assert math.isnan(summary.permutation_p([], [0.1]))


FEW_RATES = st.lists(st.floats(0, 1, allow_nan=False), min_size=1, max_size=6)  # up to C(12, 6) splits


@settings(max_examples=40, deadline=None)
@given(FEW_RATES, FEW_RATES, st.floats(-1, 1))
def test_permutation_p_is_symmetric_and_shift_free_of_the_labels(a, b, c):
    """Swapping the groups, or adding a constant to every value, leaves p as it is; it is a
    share of the splits, the observed one among them, so it is at least 1 / C(n_a + n_b, n_a)."""
    p = summary.permutation_p(a, b)
    assert p == pytest.approx(summary.permutation_p(b, a))
    assert p == pytest.approx(summary.permutation_p([v + c for v in a], [v + c for v in b]), abs=1e-9)
    assert 1 / math.comb(len(a) + len(b), len(a)) - 1e-12 <= p <= 1.0


def test_mean_ci_hand_computed_example():
    """The transition steps' interval (Student t). x = 0.80, 0.90, 1.00: mean 0.9, s = 0.1,
    t_{0.975, 2} = 4.302653, so the half width is 4.302653 * 0.1 / sqrt(3) = 0.248414."""
    mean, lo, hi = summary.mean_ci([0.8, 0.9, 1.0])
    assert mean == pytest.approx(0.9)
    assert (lo, hi) == pytest.approx((0.9 - 0.248414, 0.9 + 0.248414), abs=1e-6)
    assert math.isnan(summary.mean_ci([0.5])[1]) and math.isnan(summary.mean_ci([])[0])


def test_final_transition_steps_ignore_stages_that_were_not_kept():
    """Sec. 4.3: a stage counts from the last entry after which the run never went below it;
    here a run that entered stage 3 and fell back to stage 1 keeps stage 1 only."""
    moves = [(0, 1, 4.67), (1, 2, 6.18), (2, 3, 11.28), (3, 2, 12.59), (2, 1, 13.18), (1, 2, 17.68), (2, 1, 18.85)]
    rows = [{"from_stage": a, "to_stage": b, "env_step": s * 1e6} for a, b, s in moves]
    steps = summary.final_transition_steps(rows)
    assert steps[0] == 4.67e6 and math.isnan(steps[1]) and math.isnan(steps[2])
    kept = rows[:6]  # had it stopped after the second 1 -> 2
    assert summary.final_transition_steps(kept)[:2] == [4.67e6, 17.68e6]


def test_reproduce_runs_skips_finished_jobs_and_summarises(tmp_path, capsys):
    """2 methods x 2 seeds on a tiny budget, end to end through real train/eval commands: each
    eval row of summary.csv is the mean and median over the seeds of the eval.csv values in
    the run folders; a second call runs nothing and rewrites the same summary."""
    argv = ["--parts", "train", "eval", "--methods", "harl-ac", "dr", "--seeds", "2", "--workers", "2", "--total-steps", "1024",
            "--num-envs", "4", "--episodes", "4", "--sea-states", "0", "4", "--out", str(tmp_path), "--no-progress"]
    assert harlac.reproduce_command(argv) == 0
    out = capsys.readouterr().out
    assert "4 jobs, 0 finished already, 4 to run on 2 workers, roughly " in out
    assert sorted(l.split(":")[0] for l in out.splitlines() if ": done (the job " in l) == [
        "dr seed 0", "dr seed 1", "harl-ac seed 0", "harl-ac seed 1"]  # a line a job as it ends
    for m in ("harl-ac", "dr"):
        for s in (0, 1):
            run = tmp_path / f"{m}-seed{s}"
            for name in ("config.json", "progress.csv", "transitions.csv", "checkpoint.pt", "eval.csv",
                         "eval_exposure.csv", "exposure.csv", "reproduce.log"):
                assert (run / name).exists(), f"{run / name} missing"
    with open(tmp_path / "summary.csv") as f:
        written = list(csv.DictReader(f))
    assert len(written) == 2 * (2 * 3 + 3 + 3)  # eval, transitions, train rows per method
    evals = [r for r in written if r["kind"] == "eval"]
    assert {(r["method"], r["key"], r["metric"]) for r in evals} == {
        (m, k, metric) for m in ("harl-ac", "dr") for k in ("0", "4") for metric in ("success", "crash", "timeout")}
    for r in evals:
        csvs = [runs.read_csv(tmp_path / f"{r['method']}-seed{s}" / "eval.csv") for s in (0, 1)]
        seeds = [float(e[r["metric"]]) for rows in csvs for e in rows if e["sea_state"] == r["key"]]
        assert int(r["n"]) == len(seeds) == 2
        assert float(r["mean"]) == pytest.approx(statistics.mean(seeds))
        assert float(r["median"]) == pytest.approx(statistics.median(seeds))
    assert harlac.reproduce_command(argv) == 0
    assert "4 jobs, 4 finished already, 0 to run" in capsys.readouterr().out
    with open(tmp_path / "summary.csv") as f:
        assert list(csv.DictReader(f)) == written
    # a larger budget: the run resumes, then is evaluated again; more episodes: eval only
    no_attack = reproduce.JobParts(("train", "eval"))
    cmds = reproduce.job_commands(str(tmp_path), "dr", 0, 2048, 4, [0, 4], 4, job=no_attack)
    assert [c[:2] for c in cmds] == [["train", "--resume"], ["eval", str(tmp_path / "dr-seed0")]]
    cmds = reproduce.job_commands(str(tmp_path), "dr", 0, 1024, 64, [0, 4], 4, job=no_attack)
    assert [c[:1] for c in cmds] == [["eval"]]


def test_the_start_line_says_roughly_how_long_the_jobs_left_take(tmp_path):
    """job_seconds: a new run's training and the fresh wind's steps at TRAIN_STEPS_PER_S, the
    episodes of eval, of the attack (a stage-3 snapshot every snapshot_every steps of the
    budget, and the final Team A) and of the sweep at EPISODES_PER_S; the start line: the
    longer of the jobs' sum over the workers and the longest job."""
    job = reproduce.JobParts(attack_steps=1_000, attack_episodes=8, sweep_episodes=4)
    total = 3 * config.TrainConfig.snapshot_every + 1  # three snapshots at most
    cmds = reproduce.job_commands(str(tmp_path), "dr", 0, total, 16, [0, 4], 4, job=job)
    assert [c[0] for c in cmds] == ["train", "eval", "attack", "attack", "sweep"]
    played = 16 * 2 + 3 * 12 * 8 + 13 * 8 + 25 * 4  # eval; dr's 12 winds a snapshot; 13 with fresh; the grid
    want = (total + 1_000) / reproduce.TRAIN_STEPS_PER_S + played / sweep.EPISODES_PER_S
    assert reproduce.job_seconds(str(tmp_path / "dr-seed0"), "dr", cmds, total, 16, [0, 4], job) == pytest.approx(want)
    assert reproduce.job_seconds(str(tmp_path / "dr-seed0"), "dr", [], total, 16, [0, 4], job) == 0
    jobs = [("dr", 0, ["x"]), ("dr", 1, []), ("dr", 2, ["x"])]
    line = reproduce.start_line(jobs, [jobs[0], jobs[2]], 2, [7_200, 600])
    assert line.startswith("3 jobs, 1 finished already, 2 to run on 2 workers, roughly 2.0 h (")
    assert reproduce.start_line(jobs, [jobs[0], jobs[2]], 2, [1_800, 1_800]).split(" (")[0].endswith("30 min")
    assert reproduce.start_line(jobs[1:2], [], 2, []) == "1 jobs, 1 finished already, 0 to run on 2 workers"
    assert [flags.rough_duration(s) for s in (0.2, 40, 720, 3.5 * 3600, 16.4 * 3600)] == ["1 s", "40 s", "12 min",
                                                                                            "3.5 h", "16 h"]


def write_rows(path, rows):
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def test_summarize_by_hand(tmp_path):
    """Three seeds with success 0.8 / 0.9 / 1.0 at sea state 4: median 0.9, mean 0.9 and
    the bootstrap CI of the same values; the paper's 96.3% beside it; a seed that did not keep
    stage 3 leaves that transition out (n = 2), its interval Student's t."""
    for s, (succ, to3) in enumerate(((0.8, 3), (0.9, 3), (1.0, 2))):
        run = tmp_path / f"harl-ac-seed{s}"
        write_rows(run / "eval.csv", [{"sea_state": 4, "sigma": 4.0, "episodes": 64, "success": succ,
                                       "crash": 1 - succ, "timeout": 0.0, "capture_time_s": 3.0,
                                       "checkpoint_step": 6_000_000}])
        torch.save({"env_step": 6_000_000}, run / "checkpoint.pt")
        moves = [(0, 1, 1e6), (1, 2, 2e6), (2, 3, 3e6 + s * 1e6)] + ([(3, 2, 5e6)] if to3 == 2 else [])
        write_rows(run / "transitions.csv", [{"batch": k, "env_step": e, "from_stage": a, "to_stage": b,
                                               "r_bar": 0.6} for k, (a, b, e) in enumerate(moves)])
        write_rows(run / "progress.csv", [{"iteration": 1, "success": succ, "crash": 1 - succ, "timeout": 0.0}])
    partial = tmp_path / "harl-ac-seed3"  # trained short of the budget: left out
    write_rows(partial / "progress.csv", [{"iteration": 1, "success": 0.0, "crash": 1.0, "timeout": 0.0}])
    torch.save({"env_step": 1_000_000}, partial / "checkpoint.pt")
    summarized = summary.summarize(str(tmp_path), ["harl-ac"], 4, [4], total_steps=6_000_000)
    rows = {(r["kind"], r["key"], r["metric"]): r for r in summarized}
    ev = rows[("eval", "4", "success")]
    assert ev["n"] == 3 and ev["median"] == pytest.approx(0.9) and ev["mean"] == pytest.approx(0.9)
    assert (ev["ci_low"], ev["ci_high"]) == pytest.approx(reference_bootstrap([0.8, 0.9, 1.0]), abs=1e-12)
    assert ev["ci"] == "bootstrap" and ev["paper"] == pytest.approx(0.963)
    t3 = rows[("transition", "2->3", "env_step")]
    assert t3["n"] == 2 and t3["mean"] == pytest.approx(3.5e6) and t3["paper"] == 108e6
    assert t3["ci"] == "t" and (t3["ci_low"], t3["ci_high"]) == pytest.approx(summary.mean_ci([3e6, 4e6])[1:])
    assert rows[("transition", "0->1", "env_step")]["n"] == 3
    assert rows[("train", "final", "success")]["mean"] == pytest.approx(0.9)


def test_reproduce_refuses_a_run_folder_of_another_config(tmp_path, capsys):
    run = tmp_path / "dr-seed0"
    run.mkdir()
    import json

    with open(run / "config.json", "w") as f:
        f.write(runs.config_to_json(config.TrainConfig(method="dr", seed=0, rollout_steps=16, out=str(run))))
    code = harlac.reproduce_command(["--methods", "dr", "--seeds", "1", "--out", str(tmp_path), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 1 and "another config" in err and "rollout_steps" in err
    assert json.load(open(run / "config.json"))["rollout_steps"] == 16  # untouched


def test_a_default_run_written_before_max_log_std_existed_is_accepted(tmp_path):
    """config.json of runs trained before the max_log_std option existed has no max_log_std key: read as None, it is
    the default config, so reproduce must take the run folder rather than refuse it."""
    import json

    run = tmp_path / "harl-ac-seed0"
    run.mkdir()
    saved = json.loads(runs.config_to_json(config.TrainConfig(method="harl-ac", seed=0, out=str(run))))
    del saved["team_a_happo"]["max_log_std"]
    (run / "config.json").write_text(json.dumps(saved))
    reproduce.check_run_config(str(run), "harl-ac", 0, 64)  # no error
    saved["team_a_happo"]["max_log_std"] = -0.5  # a capped run is another config
    (run / "config.json").write_text(json.dumps(saved))
    with pytest.raises(ValueError, match="team_a_happo"):
        reproduce.check_run_config(str(run), "harl-ac", 0, 64)


def test_runs_trained_before_the_clock_are_the_paper_critics_config(tmp_path):
    """A config.json without the critic_sees_clock key means the paper's critics: reproduce
    takes such a run with --no-critic-sees-clock, refuses it by default with a message that
    names the key, and trains new runs with the flag it was given."""
    import json

    run = tmp_path / "dr-seed0"
    run.mkdir()
    saved = json.loads(runs.config_to_json(config.TrainConfig(method="dr", seed=0, out=str(run))))
    del saved["critic_sees_clock"]
    (run / "config.json").write_text(json.dumps(saved))
    reproduce.check_run_config(str(run), "dr", 0, 64, critic_sees_clock=False)  # no error
    with pytest.raises(ValueError, match="critic_sees_clock"):
        reproduce.check_run_config(str(run), "dr", 0, 64)
    train = reproduce.job_commands(str(tmp_path), "harl-ac", 1, 64, 4, [0], 4, critic_sees_clock=False)[0]
    assert train[0] == "train" and "--no-critic-sees-clock" in train
    cfg, _, _, _ = harlac.parse_train_args(train[1:])
    assert cfg.critic_sees_clock is False
    assert cfg.update_threads == 1  # a worker keeps to its core, whatever `train` would choose


def test_summary_markdown_puts_ours_beside_the_papers():
    rows = [summary.stats_row("harl-ac", "eval", "5", m, v, p) for m, v, p in
            (("success", [0.2, 0.4], 0.94), ("crash", [0.5, 0.5], math.nan), ("timeout", [0.3, 0.1], math.nan))]
    rows += [summary.stats_row("harl-ac", "transition", k, "env_step", v, p) for k, v, p in
             (("0->1", [4e6, 6e6], 37e6), ("1->2", [], 93e6), ("2->3", [], 108e6))]
    rows += [summary.stats_row("harl-ac", "train", "final", m, [v, v], 0.908 if m == "success" else math.nan)
             for m, v in (("success", 0.7), ("crash", 0.1), ("timeout", 0.2))]
    text = summary.summary_markdown(rows).splitlines()
    assert "percentile bootstrap over seeds, 10,000 resamples" in text[0] and text[1] == ""
    assert text[2] == "| method (runs) | sea state 5 |"
    # two seeds: the bootstrap interval is [min, max] (the t interval would be [-97.1, 157.1])
    assert text[4] == "| harl-ac (2) | 30.0 [20.0, 40.0] / 50.0 / 20.0 |"
    assert text[5] == "| paper, harl-ac | 94.0 |"
    assert text[-1] == ("| harl-ac (2) | 70.0 / 10.0 / 20.0 | 90.8 | 5.00 M (kept by 2); paper 37 M "
                        "| kept by none; paper 93 M | kept by none; paper 108 M |")


def test_a_job_stopped_by_ctrl_c_stops_the_reproduction(tmp_path, monkeypatch):
    """A child that exits with 130 (train stopped by SIGINT, checkpoint saved) must not be
    followed by its eval or by new jobs: run_job sets the shared stop flag."""
    import types

    calls = []

    def fake_run(cmd, **kwargs):
        calls.append(cmd)
        return types.SimpleNamespace(returncode=130)

    monkeypatch.setattr(reproduce.subprocess, "run", fake_run)
    stop = {"requested": False}
    error = reproduce.run_job(str(tmp_path / "dr-seed3"), [["train", "--out", "x"], ["eval", "x"]], stop, 100)
    assert error == "not finished: interrupted" and stop["requested"] and len(calls) == 1
    assert reproduce.run_job(str(tmp_path / "dr-seed4"), [["train"]], stop, 100) == "not finished: interrupted"
    assert len(calls) == 1  # the next job starts nothing


def fake_finished_run(run, steps, sea_states, episodes):
    """A run folder as train + eval leave it, as far as reproduce looks: trained ``steps``,
    evaluated on that checkpoint."""
    torch.save({"env_step": steps}, run / "checkpoint.pt")
    write_rows(run / "eval.csv", [{"sea_state": s, "episodes": episodes, "success": 0.5, "crash": 0.5,
                                   "timeout": 0.0, "checkpoint_step": steps} for s in sea_states])
    write_rows(run / "progress.csv", [{"iteration": 1, "success": 0.5, "crash": 0.5, "timeout": 0.0}])


def test_listed_jobs_are_the_jobs_reproduce_runs(tmp_path, monkeypatch, capsys):
    """--list-jobs prints, one line per job, exactly the commands reproduce runs with the same
    flags (caught at its subprocess call): a finished run is not listed, a partly trained one
    resumes, the others start fresh; seed-major, train && eval, flags passed through."""
    flags = ["--parts", "train", "eval", "--methods", "harl-ac", "dr", "--seeds", "2", "--total-steps", "64", "--num-envs", "4",
             "--episodes", "4", "--sea-states", "0", "4", "--out", str(tmp_path), "--no-critic-sees-clock"]
    (tmp_path / "dr-seed0").mkdir()
    fake_finished_run(tmp_path / "dr-seed0", 512, [0, 4], 4)
    (tmp_path / "harl-ac-seed1").mkdir()
    torch.save({"env_step": 32}, tmp_path / "harl-ac-seed1" / "checkpoint.pt")
    assert harlac.reproduce_command(["--list-jobs", *flags]) == 0
    captured = capsys.readouterr()
    listed = captured.out.splitlines()
    assert "3 of 4 jobs listed (1 finished already)" in captured.err
    ran = []

    def fake_run(cmd, **kwargs):  # stands for train / eval: a train leaves its checkpoint
        assert cmd[:2] == [sys.executable, reproduce.HARLAC]
        ran.append(cmd[2:])
        if cmd[2] == "train":
            run = cmd[cmd.index("--resume" if "--resume" in cmd else "--out") + 1]
            torch.save({"env_step": 64}, os.path.join(run, "checkpoint.pt"))
        return subprocess.CompletedProcess(cmd, 0)

    monkeypatch.setattr(reproduce.subprocess, "run", fake_run)
    assert harlac.reproduce_command([*flags, "--workers", "1"]) == 0
    jobs = {}  # run folder -> its commands, in the order run (one worker: the order submitted)
    for cmd in ran:
        run = cmd[1] if cmd[0] == "eval" else cmd[cmd.index("--resume" if "--resume" in cmd else "--out") + 1]
        jobs.setdefault(run, []).append("python harlac.py " + shlex.join(cmd))
    assert listed == [" && ".join(c) for c in jobs.values()]
    assert list(jobs) == [str(tmp_path / r) for r in ("harl-ac-seed0", "harl-ac-seed1", "dr-seed1")]
    assert listed[1].startswith(f"python harlac.py train --resume {tmp_path / 'harl-ac-seed1'} --total-steps 64")
    assert " && python harlac.py eval " in listed[0] and "--no-critic-sees-clock" in listed[0]
    assert "--episodes 4 --num-envs 4 --overwrite --no-progress --sea-states 0 4" in listed[2]


def test_listed_jobs_of_a_relative_out_run_from_the_repository_root(tmp_path, monkeypatch):
    """A relative --out stays relative when listed from the repository root; listed from
    elsewhere it is made absolute, so the lines still run from the root."""
    monkeypatch.chdir(reproduce.ROOT)
    lines, jobs = reproduce.list_jobs(["dr"], 1, 64, 4, [0], os.path.join("no-such-dir", "out"), 4)
    assert jobs == 1 and f" --out {os.path.join('no-such-dir', 'out', 'dr-seed0')} " in lines[0]
    monkeypatch.chdir(tmp_path)
    lines, _ = reproduce.list_jobs(["dr"], 1, 64, 4, [0], "out", 4)
    assert f" --out {tmp_path / 'out' / 'dr-seed0'} " in lines[0]


def test_list_jobs_flag_errors_name_the_flags(tmp_path, capsys):
    with pytest.raises(SystemExit):
        harlac.reproduce_command(["--list-jobs", "--summarize-only", "--out", str(tmp_path)])
    assert "--list-jobs and --summarize-only" in capsys.readouterr().err
    run = tmp_path / "dr-seed0"
    run.mkdir()
    (run / "config.json").write_text(runs.config_to_json(config.TrainConfig(method="dr", seed=0, rollout_steps=16,
                                                                            out=str(run))))
    assert harlac.reproduce_command(["--list-jobs", "--methods", "dr", "--seeds", "1", "--out", str(tmp_path)]) == 1
    captured = capsys.readouterr()
    assert captured.out == "" and "another config" in captured.err and len(captured.err.strip().splitlines()) == 1


def test_a_listed_job_runs_from_the_repository_root_and_is_then_summarised(tmp_path, capsys):
    """Tiny: the one listed line of a dr seed runs in a shell from the repository root (train
    && eval); listed again, nothing is left; --summarize-only then aggregates the folder."""
    flags = ["--parts", "train", "eval", "--methods", "dr", "--seeds", "1", "--total-steps", "64", "--num-envs", "4", "--episodes", "2",
             "--sea-states", "0", "--out", str(tmp_path)]
    assert harlac.reproduce_command(["--list-jobs", *flags]) == 0
    (line,) = capsys.readouterr().out.splitlines()
    path = os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", "")  # `python` is this one
    done = subprocess.run(line, shell=True, cwd=reproduce.ROOT, capture_output=True, text=True,
                          env={**os.environ, "PATH": path}, timeout=600)
    assert done.returncode == 0, done.stderr[-500:]
    assert (tmp_path / "dr-seed0" / "eval.csv").exists()
    assert harlac.reproduce_command(["--list-jobs", *flags]) == 0
    captured = capsys.readouterr()
    assert captured.out == "" and "0 of 1 jobs listed (1 finished already)" in captured.err
    assert harlac.reproduce_command(["--summarize-only", *flags]) == 0
    with open(tmp_path / "summary.csv") as f:
        rows = [r for r in csv.DictReader(f) if r["kind"] == "eval"]
    assert {r["n"] for r in rows} == {"1"} and len(rows) == 3


def fake_attack_and_sweep(run, steps, method, sigma=7.0, episodes=512, fresh_steps=2_000_000, sweep_episodes=256):
    """attack.csv, attack_progress.csv and sweep.csv as `attack` and `sweep` leave them, as far
    as reproduce looks (the winds, sigma, episodes, the fresh agent's last step, the grid)."""
    write_rows(run / "attack.csv", attack_rows.with_worst_corner([
        {"method": method, "wind": w, "corner": "", "sigma": sigma, "episodes": episodes, "success": 0.9,
         "crash": 0.05, "timeout": 0.05, "checkpoint_step": steps} for w in attack_rows.expected_winds(method)]))
    write_rows(run / "attack_progress.csv", [{"iteration": 1, "env_step": fresh_steps}])
    write_rows(run / "sweep.csv", [{"run": str(run), "method": method, "seed": 0, "sigma": s, "v_max": v,
                                    "episodes": sweep_episodes, "success": 0.5, "crash": 0.5, "timeout": 0.0,
                                    "checkpoint_step": steps} for s in sweep.SWEEP_SIGMAS for v in sweep.SWEEP_V_MAX])


def test_a_job_attacks_and_sweeps_the_final_team_a_once(tmp_path):
    """After train and eval a job attacks the final Team A at stage 3's sigma and sweeps it
    into its own sweep.csv; a run whose files cover that checkpoint needs nothing; trained
    further (a larger budget) it needs every part again; too few episodes redo that part."""
    run = tmp_path / "dr-seed0"
    run.mkdir()
    (run / "config.json").write_text(runs.config_to_json(config.TrainConfig(method="dr", seed=0, num_envs=4,
                                                                            out=str(run))))
    fake_finished_run(run, 512, [0], 4)
    cmds = reproduce.job_commands(str(tmp_path), "dr", 0, 512, 4, [0], 4)
    assert cmds == [["attack", str(run), "--sigma", "7.0", "--steps", "2000000", "--episodes", "512", "--num-envs",
                     "4", "--no-progress"],
                    ["sweep", str(run), "--episodes", "256", "--num-envs", "4", "--out", str(run / "sweep.csv"),
                     "--overwrite", "--no-progress"]]
    fake_attack_and_sweep(run, 512, "dr")
    assert reproduce.job_commands(str(tmp_path), "dr", 0, 512, 4, [0], 4) == []
    played = runs.read_csv(run / "attack.csv")  # attacked before the corners existed: only they are played
    write_rows(run / "attack.csv", [r for r in played if not r["wind"].startswith("corner")
                                    and r["wind"] != attack.WORST_CORNER])
    assert reproduce.job_commands(str(tmp_path), "dr", 0, 512, 4, [0], 4) == [
        ["attack", str(run), "--sigma", "7.0", "--steps", "2000000", "--episodes", "512", "--num-envs", "4",
         "--winds", *adversary.CORNERS, "--no-progress"]]
    rows = summary.summarize(str(tmp_path), ["dr"], 1, [0], 512, 4, (7.0, 512, 2_000_000))
    assert {r["key"] for r in rows if r["kind"] == "attack"} == set(attack.REPORTED_WINDS) - {"learned", "worst-corner"}
    write_rows(run / "attack.csv", played)
    assert [c[:3] for c in reproduce.job_commands(str(tmp_path), "dr", 0, 1024, 4, [0], 4)][1:] == [
        ["eval", str(run), "--episodes"], ["attack", str(run), "--snapshots"], ["attack", str(run), "--sigma"],
        ["sweep", str(run), "--episodes"]]  # trained further: its snapshots (if any) and its final checkpoint
    more = reproduce.JobParts(attack_episodes=1024, sweep_episodes=512)
    assert [c[0] for c in reproduce.job_commands(str(tmp_path), "dr", 0, 512, 4, [0], 4, job=more)] == [
        "attack", "sweep"]
    longer = reproduce.JobParts(attack_steps=4_000_000)
    assert [c[0] for c in reproduce.job_commands(str(tmp_path), "dr", 0, 512, 4, [0], 4, job=longer)] == ["attack"]
    earlier = runs.read_csv(run / "attack.csv")  # rows of an earlier checkpoint and another sigma do not count
    write_rows(run / "attack.csv", earlier + [{**r, "checkpoint_step": 256, "success": 0.1} for r in earlier]
               + [{**r, "sigma": 4.0, "success": 0.2} for r in earlier])
    rows = summary.summarize(str(tmp_path), ["dr"], 1, [0], 512, 4, (7.0, 512, 2_000_000))
    attacked = {r["key"]: r for r in rows if r["kind"] == "attack" and r["metric"] == "success"}
    assert set(attacked) == set(attack.REPORTED_WINDS) - {"learned"}  # the corners by the worst of them
    assert {(r["n"], r["mean"]) for r in attacked.values()} == {(1, 0.9)}
    assert attack_rows.final_attack_rows(str(run), 7.0) == [r for r in runs.read_csv(run / "attack.csv")
                                                      if r["checkpoint_step"] == "512" and r["sigma"] == "7.0"]
    assert summary.merge_sweeps(str(tmp_path), ["dr", "harl-ac"], 2, str(tmp_path / "sweep.csv")) == 1
    assert len(runs.read_csv(tmp_path / "sweep.csv")) == len(sweep.SWEEP_SIGMAS) * len(sweep.SWEEP_V_MAX)


def test_a_job_attacks_each_snapshot_once_and_the_final_one_only_with_a_fresh_wind(tmp_path):
    """A run with stage-3 snapshots: the job attacks those that lack winds (``attack --snapshots``
    plays only what is missing); the final checkpoint, a snapshot too, then needs only ``fresh``;
    when every snapshot is covered the job has nothing left to attack."""
    run = tmp_path / "harl-ac-seed0"
    run.mkdir()
    (run / "config.json").write_text(runs.config_to_json(config.TrainConfig(method="harl-ac", seed=0, num_envs=4,
                                                                            out=str(run))))
    fake_finished_run(run, 512, [0], 4)
    fake_attack_and_sweep(run, 512, "harl-ac")
    assert reproduce.job_commands(str(tmp_path), "harl-ac", 0, 512, 4, [0], 4) == []
    for step in (256, 512):
        torch.save({"env_step": step}, run / f"snapshot_step{step}.pt")
    assert attack_rows.missing_snapshot_winds(str(run), 7.0, 512) == {256: list(attack.SNAPSHOT_WINDS)}
    snapshot_cmd = ["attack", str(run), "--snapshots", "--sigma", "7.0", "--episodes", "512", "--num-envs", "4",
                    "--no-progress"]
    assert reproduce.job_commands(str(tmp_path), "harl-ac", 0, 512, 4, [0], 4) == [snapshot_cmd]
    final = runs.read_csv(run / "attack.csv")
    write_rows(run / "attack.csv", [r for r in final if r["wind"] != "zero"])  # the final snapshot lacks zero
    assert attack_rows.missing_snapshot_winds(str(run), 7.0, 512)[512] == ["zero"]
    assert reproduce.job_commands(str(tmp_path), "harl-ac", 0, 512, 4, [0], 4) == [snapshot_cmd]
    write_rows(run / "attack.csv", final + [{**r, "checkpoint_step": 256} for r in final])
    assert reproduce.job_commands(str(tmp_path), "harl-ac", 0, 512, 4, [0], 4) == []


def test_summarising_one_method_keeps_the_other_methods_rows(tmp_path):
    """summary.csv and sweep.csv of a folder hold every method summarised there: summarising one
    method again replaces its rows and keeps the others' (a kit variant beside the reproduction),
    in the methods' order, so the files do not change with the order they were summarised in."""
    for m in ("harl-ac", "dr"):
        run = tmp_path / f"{m}-seed0"
        run.mkdir()
        fake_finished_run(run, 512, [0], 4)
        fake_attack_and_sweep(run, 512, m)
    reproduce.write_summary(str(tmp_path), ["harl-ac", "dr"], 1, [0], 512, 4)
    both = runs.read_csv(tmp_path / "summary.csv")
    swept = runs.read_csv(tmp_path / "sweep.csv")
    eval_csv = tmp_path / "harl-ac-seed0" / "eval.csv"
    write_rows(eval_csv, [{**r, "success": 0.25} for r in runs.read_csv(eval_csv)])
    reproduce.write_summary(str(tmp_path), ["harl-ac"], 1, [0], 512, 4)
    again = runs.read_csv(tmp_path / "summary.csv")
    assert [r for r in again if r["method"] == "dr"] == [r for r in both if r["method"] == "dr"]
    success = {r["mean"] for r in again if (r["method"], r["kind"], r["metric"]) == ("harl-ac", "eval", "success")}
    assert success == {"0.25"} and len(again) == len(both)
    assert [r["method"] for r in again] == [r["method"] for r in both]  # the same order whichever was summarised last
    assert runs.read_csv(tmp_path / "sweep.csv") == swept


def test_parts_without_train_are_a_flag_error(tmp_path, capsys):
    with pytest.raises(SystemExit):
        harlac.reproduce_command(["--parts", "eval", "--list-jobs", "--out", str(tmp_path)])
    assert "--parts must include train" in capsys.readouterr().err


def test_the_claim_compares_the_methods_runs_and_lays_the_map_out_by_sigma_and_v_max(tmp_path):
    """experiments.claim on two HARL-AC and two DR runs: the eval difference at each sea state
    is the bootstrap difference of the runs' values, bold where its interval excludes 0, and
    the robustness grid puts each cell at its sigma's row and V_max's column."""
    claim = importlib.import_module("experiments.claim.__main__")
    success = {("harl-ac", 0): 0.6, ("harl-ac", 1): 0.8, ("dr", 0): 0.9, ("dr", 1): 0.95}
    for (m, s), succ in success.items():
        run = tmp_path / f"{m}-seed{s}"
        write_rows(run / "eval.csv", [{"sea_state": k, "sigma": 0.0, "episodes": 64, "success": succ if k == 10 else 1.0,
                                       "crash": 0.0, "timeout": 0.0, "capture_time_s": 3.0,
                                       "checkpoint_step": 6_000_000} for k in (0, 4, 5, 7, 8, 10)])
        torch.save({"env_step": 6_000_000}, run / "checkpoint.pt")
        write_rows(run / "sweep.csv", [{"run": str(run), "method": m, "seed": s, "sigma": sig, "v_max": v, "episodes": 64,
                                        "success": succ if (sig, v) == (16.0, 18.0) else 1.0, "crash": 0.0,
                                        "timeout": 0.0, "checkpoint_step": 6_000_000}
                                       for sig in (7.0, 16.0) for v in (13.0, 18.0)])
    a, b = claim.side("harl-ac", str(tmp_path)), claim.side("dr", str(tmp_path))
    assert a == (str(tmp_path), "harl-ac", "HARL-AC") and b[2] == "DR"
    per = [claim.outcomes_of(a), claim.outcomes_of(b)]
    ev = {r["key"]: r for r in claim.eval_rows(per)}
    want = summary.bootstrap_difference_ci([0.6, 0.8], [0.9, 0.95])
    assert (ev["10"]["difference"], ev["10"]["ci_low"], ev["10"]["ci_high"]) == pytest.approx(want)
    assert ev["10"]["difference"] == pytest.approx(0.7 - 0.925) and ev["10"]["n_a"] == 2
    assert ev["10"]["p_permutation"] == pytest.approx(1 / 3)  # 2 of the 6 splits are as far apart
    assert claim.cell(ev["10"]).startswith("**-22.5 [") and claim.cell(ev["4"]) == "+0.0 [+0.0, +0.0]"
    lines = claim.grid(claim.sweep_rows(per)).splitlines()
    assert lines[0] == "| sigma \\ V_max (m/s) | 13 | 18 |"
    assert lines[2].startswith("| 7 | +0.0 [+0.0, +0.0] | +0.0 [+0.0, +0.0] |")
    assert lines[3].startswith("| 16 | +0.0 [+0.0, +0.0] | **-22.5 [")
    claim.main(str(tmp_path))  # its rows go under the folder it read
    written = runs.read_csv(tmp_path / "experiments" / "claim" / "claim.csv")
    assert [r["key"] for r in written if r["comparison"] == "sea state"] == ["0", "4", "5", "7", "8", "10"]
    # another side: HARL-AC's runs of another folder against this folder's DR, into a file of its own
    other = tmp_path / "wind-x"
    (other / "harl-ac-seed0").mkdir(parents=True)
    for f in ("eval.csv", "checkpoint.pt", "sweep.csv"):
        (other / "harl-ac-seed0" / f).write_bytes((tmp_path / "harl-ac-seed1" / f).read_bytes())
    claim.main(str(tmp_path), a=f"{other}:harl-ac")
    vs = runs.read_csv(tmp_path / "experiments" / "claim" / "claim-harl-ac-wind-x-vs-dr.csv")
    ten = next(r for r in vs if r["comparison"] == "sea state" and r["key"] == "10")
    assert (ten["n_a"], float(ten["mean_a"]), ten["n_b"]) == ("1", 0.8, "2")
    with pytest.raises(ValueError, match="METHOD must be one of"):
        claim.side("results:harlac")


def test_the_claims_attacks_compare_each_wind_model_apart_and_the_gust_attacks_play_what_a_model_lacks(tmp_path):
    """Rows of one attack.csv under two wind models are two tables of the claim (the kit's model
    first, as "attack"), never mixed: a run attacked under one model only counts under that one,
    and a model only one side was attacked under is no table; ``experiments.gust_attacks``
    plays, under each model, the winds the run lacks there."""
    claim = importlib.import_module("experiments.claim.__main__")
    gusts = importlib.import_module("experiments.gust_attacks.__main__")
    for m, s, succ in (("harl-ac", 0, 0.9), ("harl-ac", 1, 0.8), ("dr", 0, 0.7), ("dr", 1, 0.6)):
        run = tmp_path / f"{m}-seed{s}"
        run.mkdir()
        (run / "config.json").write_text(runs.config_to_json(config.TrainConfig(method=m, seed=s, num_envs=4, out=str(run))))
        fake_finished_run(run, 512, [0, 4, 5, 7, 8, 10], 4)
        fake_attack_and_sweep(run, 512, m)  # the kit's model, success 0.9 against every wind
        rows = [{**r, "tau_mean_s": "", "a_max_mps2": ""} for r in runs.read_csv(run / "attack.csv")]  # as older rows
        if (m, s) != ("dr", 1):  # the corners again under the gusting model, weaker than the kit's
            rows += [{**r, "success": succ, "tau_mean_s": 0.5, "a_max_mps2": 16.0} for r in rows if r["wind"] in adversary.CORNERS]
        write_rows(run / "attack.csv", attack_rows.with_worst_corner(rows))
    per = [claim.outcomes_of(claim.side(m, str(tmp_path))) for m in ("harl-ac", "dr")]
    at = claim.attack_rows(per)
    kit = {r["key"]: r for r in at if r["comparison"] == "attack"}
    gust = {r["key"]: r for r in at if r["comparison"] == "attack, tau_mean 0.5 s, a_max 16 m/s^2"}
    assert len(at) == len(kit) + len(gust) and at[0]["comparison"] == "attack"
    assert kit["worst-corner"]["mean_a"] == pytest.approx(0.9) and kit["worst-corner"]["n_b"] == 2
    assert list(gust) == ["worst-corner"] and gust["worst-corner"]["mean_a"] == pytest.approx(0.85)
    assert (gust["worst-corner"]["n_b"], gust["worst-corner"]["mean_b"]) == (1, pytest.approx(0.7))  # DR seed 1: not under it
    per[1] = [{k: v for k, v in o.items() if k[:2] != ("attack", gusts.GUST_MODEL)} for o in per[1]]
    assert [r["comparison"] for r in claim.attack_rows(per)] == ["attack"] * len(kit)  # a model one side lacks: no rows
    run = str(tmp_path / "harl-ac-seed0")
    assert gusts.to_play(run, attack_rows.KIT_MODEL) == ()
    assert gusts.to_play(run, gusts.GUST_MODEL) == ("zero", "push-away", "push-along-velocity", "learned")
    assert gusts.to_play(str(tmp_path / "dr-seed1"), gusts.GUST_MODEL) == gusts.winds_of(str(tmp_path / "dr-seed1"))
    assert "learned" not in gusts.winds_of(str(tmp_path / "dr-seed0"))


def test_the_claim_without_runs_is_a_one_line_error(tmp_path):
    claim = importlib.import_module("experiments.claim.__main__")
    with pytest.raises(SystemExit, match="no evaluated runs of harl-ac in .* or dr in .*harlac.py reproduce"):
        claim.main(str(tmp_path))
    (tmp_path / "dr-seed0").symlink_to(os.path.abspath("results/dr-seed0"))
    with pytest.raises(SystemExit, match="no evaluated runs of harl-ac-fixed-sigma in "):
        claim.main(str(tmp_path), a="harl-ac-fixed-sigma")  # one side without runs: nothing is written
    assert not (tmp_path / "experiments").exists()


def test_a_run_of_the_single_wind_agent_is_another_config_unless_asked_for(tmp_path):
    """A harl-ac run whose config.json predates ``wind_happo`` holds the paper's single wind
    agent: a default job refuses it, naming --wind-happo; ``--wind-happo members=1`` accepts it
    (members=1 and no setting are one agent) and trains new runs with the flag."""
    run = tmp_path / "harl-ac-seed0"
    run.mkdir()
    saved = json.loads(runs.config_to_json(config.TrainConfig(method="harl-ac", seed=0, num_envs=4, out=str(run))))
    assert saved["wind_happo"] == config.WIND_HAPPO == {"members": 3, "crowding_coef": 1.0}
    del saved["wind_happo"]  # as the runs trained before the key have it
    (run / "config.json").write_text(json.dumps(saved))
    fake_finished_run(run, 512, [0], 4)
    fake_attack_and_sweep(run, 512, "harl-ac")
    with pytest.raises(ValueError, match="wind_happo differ.*--wind-happo gives its settings"):
        reproduce.job_commands(str(tmp_path), "harl-ac", 0, 512, 4, [0], 4)
    single = reproduce.JobParts(wind_happo=(("members", 1),))
    assert reproduce.job_commands(str(tmp_path), "harl-ac", 0, 512, 4, [0], 4, job=single) == []
    fresh = reproduce.job_commands(str(tmp_path), "harl-ac", 1, 512, 4, [0], 4, job=single)[0]
    assert fresh[:2] == ["train", "--method"] and fresh[fresh.index("--wind-happo") + 1] == "members=1"
    assert "--wind-happo" not in reproduce.job_commands(str(tmp_path), "dr", 0, 512, 4, [0], 4, job=single)[0]


def test_an_ablation_cell_trains_its_method_under_the_other_sigma_rule_in_a_folder_of_its_own(tmp_path):
    """``harl-ac-fixed-sigma`` and ``dr-bidirectional-sigma`` are train's --method with --sigma-rule,
    in OUT/<cell>-seed<k>; a folder that holds the method's own rule is another config."""
    for cell, method, rule in (("harl-ac-fixed-sigma", "harl-ac", "fixed"), ("dr-bidirectional-sigma", "dr", "bidirectional")):
        train = reproduce.job_commands(str(tmp_path), cell, 0, 512, 4, [0], 4)[0]
        assert train[:5] == ["train", "--method", method, "--sigma-rule", rule]
        assert train[train.index("--out") + 1] == str(tmp_path / f"{cell}-seed0")
        run = tmp_path / f"{cell}-seed1"
        run.mkdir()
        (run / "config.json").write_text(runs.config_to_json(config.TrainConfig(method=method, seed=1, num_envs=4,
                                                                                out=str(run))))
        with pytest.raises(ValueError, match=f"sigma_rule differ.*--sigma-rule {rule}"):
            reproduce.job_commands(str(tmp_path), cell, 1, 512, 4, [0], 4)
    assert "--sigma-rule" not in reproduce.job_commands(str(tmp_path), "dr", 0, 512, 4, [0], 4)[0]


def test_a_method_without_a_finished_run_has_no_summary_rows(tmp_path, capsys):
    """summary.csv holds only the methods with a finished run: an ablation cell whose runs are
    still training adds no rows of n = 0 to the committed summary."""
    only_dr = tmp_path / "only-dr"
    only_dr.mkdir()
    for k in range(5):
        os.symlink(os.path.abspath(os.path.join("results", f"dr-seed{k}")), only_dr / f"dr-seed{k}")
    rows = summary.summarize(str(only_dr), ["dr", "harl-ac-fixed-sigma"], 5, [0, 4, 5, 7, 8, 10])
    assert {r["method"] for r in rows} == {"dr"} and all(r["n"] == 5 for r in rows if r["kind"] == "eval")
    assert f"harl-ac-fixed-sigma: no finished run in {only_dr}" in capsys.readouterr().err
    with pytest.raises(SystemExit) as stop:
        harlac.reproduce_command(["--summarize-only", "--out", str(tmp_path / "none")])
    assert stop.value.code == 2 and "--out " + str(tmp_path / "none") + ": no such folder" in capsys.readouterr().err


def test_every_named_method_trains_with_flags_that_name_it_back():
    """A name of task.NAMED (a method, an ablation cell, a kit variant) gives train's flags; the
    config those flags make is named by it again (TrainConfig.variant), and reproduce accepts
    such a run folder as that method's."""
    import task
    for name in task.NAMED:
        args = harlac.parse_train_args([*reproduce.method_flags(name), "--out", "unused"])[0]
        assert args.variant == name, (name, reproduce.method_flags(name))
        assert {k: getattr(args, k) for k in task.variant_fields(name)} == task.variant_fields(name)
    gust = reproduce.method_flags("harl-ac-gust")
    assert gust[:4] == ["--method", "harl-ac", "--sigma-rule", "fixed"] and "--wind-tau-mean-s" in gust
    searching = harlac.parse_train_args([*gust, "--wind-search", "exploit", "--out", "unused"])[0]
    assert searching.variant == "harl-ac-fixed-sigma"  # a field beyond the variant's: not it


def test_reproduce_takes_a_run_of_a_kit_variant_as_its_own(tmp_path):
    run = tmp_path / "harl-ac-gust-seed0"
    assert harlac.main(["train", *reproduce.method_flags("harl-ac-gust"), "--num-envs", "4", "--update-threads", "1",
                        "--total-steps", "512", "--out", str(run), "--no-progress"]) == 0
    reproduce.check_run_config(str(run), "harl-ac-gust", 0, 4)
    with pytest.raises(ValueError, match="another config"):
        reproduce.check_run_config(str(run), "harl-ac-fixed-sigma", 0, 4)
