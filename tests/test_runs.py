"""Run folders (runs.py): lean checkpoints of finished runs, 6-digit CSVs, and one-line errors
for a bad checkpoint, config.json or count flag; the real training loop on a tiny budget."""

import json
import shutil

import pytest
import torch

import harlac
import progress
import runs
import train

TINY = ["--num-envs", "4", "--rollout-steps", "16", "--wind-decision-steps", "4", "--checkpoint-every", "1",
        "--no-progress"]


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A tiny harl-ac run trained to its budget (128 env steps: 2 iterations)."""
    out = tmp_path_factory.mktemp("run")
    assert harlac.main(["train", *TINY, "--total-steps", "128", "--out", str(out)]) == 0
    return out


def copy_run(finished, run):
    """A copy of the finished run to damage or extend; returns its folder."""
    shutil.copytree(finished, run)
    return run


def one_line_error(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_a_finished_run_keeps_the_policy_only_and_still_evaluates(finished):
    """The finished run's checkpoint.pt has networks and normalisers, no optimiser state, and
    loads into the same actors as the full state it was made from."""
    state = torch.load(finished / "checkpoint.pt", weights_only=True)
    assert state[runs.POLICY_ONLY] is True
    for team in state["teams"].values():
        assert not [k for k in team if k.startswith("opt_")]
        assert "critic" in team and any(k.startswith("actor_") for k in team)
    policy = runs.load_policy(str(finished))
    assert policy.env_step == 128


def test_policy_only_drops_exactly_the_optimisers():
    full = {"env_step": 5, "teams": {"A": {"actor_drone": {"w": torch.ones(2)}, "critic": {"w": torch.zeros(1)},
                                          "opt_drone": {"s": 1}, "opt_critic": {"s": 2}}}}
    lean = runs.policy_only(full)
    assert set(lean["teams"]["A"]) == {"actor_drone", "critic"} and lean["env_step"] == 5
    assert "opt_drone" in full["teams"]["A"]  # the full state is left as it was


def test_a_finished_run_trains_further_from_its_networks(finished, tmp_path, capsys):
    """--resume of a finished run goes on from its networks (the optimisers restart, and it
    says so) without repeating or losing iterations."""
    run = copy_run(finished, tmp_path / "more")
    capsys.readouterr()
    assert harlac.main(["train", "--resume", str(run), "--total-steps", "192", "--no-progress"]) == 0
    assert "optimisers' state restarted" in capsys.readouterr().err
    assert [int(r["iteration"]) for r in runs.read_csv(run / "progress.csv")] == [1, 2, 3]


def test_progress_csv_floats_have_six_significant_digits(finished):
    rows = runs.read_csv(finished / "progress.csv")
    cells = [v for r in rows for k, v in r.items() if k not in progress.TIMING_KEYS and v not in ("", "nan")]
    floats = [v for v in cells if any(c in v for c in ".e")]
    assert floats, "a tiny run logs float rewards and losses"
    for v in floats:
        mantissa = v.lower().split("e")[0].lstrip("-").replace(".", "").lstrip("0")
        assert len(mantissa) <= 6, v
    assert runs.format_value(1 / 3) == "0.333333" and runs.format_value(7) == 7 and runs.format_value("x") == "x"


@pytest.mark.parametrize("damage", ["truncated", "garbage", "empty"])
def test_a_corrupt_checkpoint_is_a_one_line_error_for_eval_and_resume(finished, tmp_path, capsys, damage):
    run = copy_run(finished, tmp_path / "broken")
    ckpt = run / "checkpoint.pt"
    data = ckpt.read_bytes()
    ckpt.write_bytes({"truncated": data[: len(data) // 2], "garbage": b"not a checkpoint" * 10, "empty": b""}[damage])
    with pytest.raises(SystemExit):
        harlac.eval_command([str(run), "--episodes", "4", "--num-envs", "2", "--no-progress"])
    line = one_line_error(capsys)
    assert str(ckpt) in line and "not a readable checkpoint" in line
    assert harlac.main(["train", "--resume", str(run), "--total-steps", "192", "--no-progress"]) == 1
    line = one_line_error(capsys)
    assert str(ckpt) in line and "not a readable checkpoint" in line


@pytest.mark.parametrize("edit, says", [
    (lambda d: d.update(num_envs="four"), "num_envs must be of type int"),
    (lambda d: d.update(seed=-3), "seed must be a non-negative integer"),
    (lambda d: d.pop("method"), "missing key(s) method"),
    (lambda d: d.update(learning_rate=1.0), "unknown key(s) learning_rate"),
    (lambda d: d.update(method="ppo"), "method must be one of"),
])
def test_a_bad_config_json_is_a_one_line_error_naming_the_file_and_key(finished, tmp_path, capsys, edit, says):
    run = copy_run(finished, tmp_path / "badcfg")
    path = run / "config.json"
    d = json.loads(path.read_text())
    edit(d)
    path.write_text(json.dumps(d))
    with pytest.raises(SystemExit):
        harlac.main(["train", "--resume", str(run), "--total-steps", "192", "--no-progress"])
    line = one_line_error(capsys)
    assert str(path) in line and says in line
    with pytest.raises(SystemExit):
        harlac.eval_command([str(run), "--episodes", "4", "--num-envs", "2", "--no-progress"])
    line = one_line_error(capsys)
    assert str(path) in line and says in line


def test_a_config_json_that_is_not_json_is_a_one_line_error(finished, tmp_path, capsys):
    run = copy_run(finished, tmp_path / "notjson")
    (run / "config.json").write_text("{method: harl-ac")
    with pytest.raises(SystemExit):
        harlac.eval_command([str(run), "--no-progress"])
    assert "not valid JSON" in one_line_error(capsys)


@pytest.mark.parametrize("argv, flag", [
    (["train", "--seed", "-1"], "--seed"),
    (["train", "--num-envs", "0"], "--num-envs"),
    (["train", "--total-steps", "-5"], "--total-steps"),
    (["train", "--rollout-steps", "0"], "--rollout-steps"),
    (["train", "--checkpoint-every", "0"], "--checkpoint-every"),
    (["train", "--torch-threads", "0"], "--torch-threads"),
    (["eval", "x", "--episodes", "0"], "--episodes"),
    (["eval", "x", "--num-envs", "-2"], "--num-envs"),
    (["eval", "x", "--seed", "-1"], "--seed"),
    (["reproduce", "--seeds", "0"], "--seeds"),
    (["reproduce", "--workers", "0"], "--workers"),
    (["reproduce", "--total-steps", "0"], "--total-steps"),
    (["reproduce", "--episodes", "-1"], "--episodes"),
    (["reproduce", "--num-envs", "0"], "--num-envs"),
    (["play", "x", "--episodes", "0"], "--episodes"),
    (["play", "x", "--seed", "-4"], "--seed"),
    (["train", "--seed", "two"], "--seed"),
])
def test_every_zero_or_negative_count_is_a_one_line_error_naming_the_flag(argv, flag, capsys):
    with pytest.raises(SystemExit) as e:
        harlac.main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert f"argument {flag}" in err and ("must be" in err), err


def test_truncating_a_csv_that_has_only_a_header_keeps_the_header(tmp_path):
    path = tmp_path / "transitions.csv"
    path.write_text("batch,env_step,from_stage,to_stage,r_bar\n")
    assert runs.truncate_csv(path, lambda r: True) == []
    assert path.read_text() == "batch,env_step,from_stage,to_stage,r_bar\n"
    runs.append_csv(path, ("batch", "env_step", "from_stage", "to_stage", "r_bar"), {"batch": 3, "env_step": 9})
    assert runs.read_csv(path) == [{"batch": "3", "env_step": "9", "from_stage": "", "to_stage": "", "r_bar": ""}]


def test_resume_with_a_switch_an_older_config_lacks_compares_its_meaning(finished, tmp_path, capsys):
    """A config.json without critic_sees_clock or terminal_time_outs was trained with them
    off: giving the same setting on --resume is no clash, giving the other is a one-line one."""
    run = copy_run(finished, tmp_path / "old")
    path = run / "config.json"
    d = json.loads(path.read_text())
    for key in ("critic_sees_clock", "terminal_time_outs"):
        d.pop(key)
    path.write_text(json.dumps(d))
    cfg, resume, _, _ = harlac.parse_train_args(["--resume", str(run), "--no-critic-sees-clock",
                                                 "--no-terminal-time-outs", "--total-steps", "192"])
    assert resume and cfg.critic_sees_clock is False and cfg.terminal_time_outs is False
    with pytest.raises(SystemExit):
        harlac.parse_train_args(["--resume", str(run), "--critic-sees-clock"])
    assert "critic_sees_clock (run: False, given: True)" in capsys.readouterr().err
