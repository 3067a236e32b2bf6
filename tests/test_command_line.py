"""The command line helps: a mistyped command or flag names the nearest one, a missing run folder
is named as missing, counts may be written 1e6, ``--wind-happo`` names the keys it takes, the
help says how episodes round, the examples run from any folder, and committed results are never
offered to ``--overwrite``. Each answer is one line."""

import json
import os
import re
import runpy
import shutil
import subprocess
import sys

import pytest

import config
import flags
import harlac
import reproduce
import runs
from evaluation import counted_episodes

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXAMPLES = os.path.join(ROOT, "examples")
REAL_PARSE = flags.Parser.parse_args


def one_line(capsys):
    """The stderr of the command just run, which must be one line."""
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def exit_code(argv):
    try:
        return harlac.main(argv)
    except SystemExit as e:
        return e.code


def parsers(monkeypatch):
    """prog -> the parser of every command (built, not run)."""
    built = {}

    def keep(self, args=None, namespace=None):
        built[self.prog] = self
        raise SystemExit(0)

    monkeypatch.setattr(flags.Parser, "parse_args", keep)
    for command in harlac.COMMANDS:
        exit_code([command])
    monkeypatch.setattr(flags.Parser, "parse_args", REAL_PARSE)
    assert len(built) == len(harlac.COMMANDS)
    return built


def positionals(parser):
    """A placeholder for each positional the parser requires."""
    return ["x" for a in parser._actions if not a.option_strings and a.nargs in (None, "+")]


def help_text(argv, capsys):
    assert exit_code([*argv, "--help"]) == 0
    return " ".join(capsys.readouterr().out.split())  # argparse's wrapping undone


# ----------------------------------------------------------------- did you mean
def test_a_mistyped_command_names_the_nearest_command(capsys):
    assert exit_code(["trian"]) == 2
    assert "unknown command 'trian'; did you mean 'train'?" in one_line(capsys)
    assert exit_code(["xyzzy"]) == 2
    line = one_line(capsys)
    assert "did you mean" not in line and "the commands: train, eval" in line


@pytest.mark.parametrize("argv, nearest", [
    (["train", "--totl-steps", "1e6"], "--total-steps"),
    (["eval", "x", "--episods", "4"], "--episodes"),
    (["reproduce", "--seds", "1"], "--seeds"),
    (["attack", "x", "--stpes", "5"], "--steps"),
    (["sweep", "x", "--sigam", "7"], "--sigma"),
    (["play", "x", "--sea-sate", "4"], "--sea-state"),
    (["figures", "--reslts", "x"], "--results"),
])
def test_a_mistyped_flag_names_the_nearest_flag_in_one_line(argv, nearest, capsys):
    assert exit_code(argv) == 2
    line = one_line(capsys)
    assert f"unrecognized arguments: {argv[-2]} {argv[-1]}; did you mean {nearest}?" in line, line


def test_a_flag_like_no_other_points_to_help(capsys):
    assert exit_code(["train", "--zzzzzz"]) == 2
    assert "`harlac.py train --help` lists the flags" in one_line(capsys)


# ----------------------------------------------------------------- run folders
@pytest.mark.parametrize("argv, shown", [
    (["eval", "results/no-such-run"], "results/no-such-run"),
    (["play", "results/no-such-run"], "results/no-such-run"),
    (["attack", "results/no-such-run"], "results/no-such-run"),
    (["sweep", "results/harl-ac-seed0", "results/no-such-run"], "results/no-such-run"),
    (["train", "--resume", "results/no-such-run"], "--resume results/no-such-run"),
])
def test_a_missing_run_folder_is_named_missing_with_the_runs_under_results(argv, shown, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert exit_code(argv) == 1
    line = one_line(capsys)
    assert f"{shown} does not exist; the run folders in results/: " in line, line
    assert "harl-ac-seed0" in line and "dr-seed4" in line and "checkpoint.pt" not in line


def test_a_missing_run_folder_lists_the_runs_beside_it(tmp_path, capsys):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "config.json").write_text("{}")
    assert exit_code(["eval", str(tmp_path / "mien")]) == 1
    assert one_line(capsys).endswith(f"does not exist; the run folders in {tmp_path}/: mine.")


# ----------------------------------------------------------------- counts
def test_every_count_flag_takes_whole_numbers_in_scientific_notation(monkeypatch, capsys):
    counted = 0
    for prog, parser in parsers(monkeypatch).items():
        for action in (a for a in parser._actions if a.type is flags.count):
            flag, counted = action.option_strings[0], counted + 1
            for text, value in (("1e6", 10 ** 6), ("2.5e5", 250_000), ("64", 64), ("100,000", 100_000)):
                got = getattr(parser.parse_args(positionals(parser) + [flag, text]), action.dest)
                assert got == value, (prog, flag, text)
            for text in ("1.5", "1e-3", "1,00"):
                with pytest.raises(SystemExit) as stop:
                    parser.parse_args(positionals(parser) + [flag, text])
                assert stop.value.code == 2
                assert one_line(capsys) == f"{prog}: argument {flag}: must be a whole number, got {text!r}"
    assert counted >= 20


def test_a_speed_flag_that_is_not_a_number_says_what_it_takes(monkeypatch, capsys):
    """attack's --sigma and sweep's --sigma / --v-max take m/s: a word or a negative number is a
    one-line error naming the flag and the unit."""
    for argv, flag in ((["attack", "results/harl-ac-seed0", "--sigma", "seven"], "--sigma"),
                       (["sweep", "results/harl-ac-seed0", "--v-max", "-3"], "--v-max")):
        assert exit_code(argv) == 2
        line = one_line(capsys)
        assert f"argument {flag}: must be" in line and "m/s" in line, line


def test_train_takes_its_budget_as_1e6():
    cfg = harlac.parse_train_args(["--total-steps", "1e6", "--num-envs", "2.5e1"])[0]
    assert (cfg.total_steps, cfg.num_envs) == (1_000_000, 25)


# ----------------------------------------------------------------- --wind-happo
@pytest.mark.parametrize("command", ["train", "reproduce"])
def test_wind_happo_names_the_keys_it_takes_in_its_error_and_help(command, capsys, tmp_path):
    argv = [command, "--wind-happo", "member=3"] + (["--list-jobs", "--out", str(tmp_path)] * (command == "reproduce"))
    assert exit_code(argv) == 2
    line = one_line(capsys)
    assert "--wind-happo: no key member (did you mean members?); the keys (HAPPOConfig's fields): " in line, line
    assert all(key in line for key in config.HAPPO_KEYS) and "unexpected keyword" not in line
    text = help_text([command], capsys)
    assert f"The keys: {', '.join(config.HAPPO_KEYS)}" in text


def test_wind_happo_keys_are_the_fields_team_b_may_change():
    cfg = config.TrainConfig(wind_happo={key: getattr(config.HAPPOConfig(), key) for key in config.HAPPO_KEYS})
    assert config.team_happo(cfg, "B") == config.HAPPOConfig()
    assert "members" in config.HAPPO_KEYS and "crowding_coef" in config.HAPPO_KEYS


# ----------------------------------------------------------------- --help
def test_help_says_episodes_round_up_to_a_multiple_of_num_envs(monkeypatch, capsys):
    """Every command with --episodes and --num-envs says how they round, as evaluation counts them."""
    assert counted_episodes(16, 64) == 64 and counted_episodes(65, 64) == 128
    with_both = 0
    for prog, parser in parsers(monkeypatch).items():
        helps = {a.option_strings[0]: a.help for a in parser._actions if a.option_strings}
        if "--num-envs" in helps:
            for flag in (f for f in helps if f.endswith("episodes")):
                assert "round up to a multiple of --num-envs" in helps[flag], (prog, flag)
                with_both += 1
    assert with_both >= 5  # eval, attack, sweep; reproduce's --episodes, --attack-episodes, --sweep-episodes


def test_train_help_names_team_a_s_happo_settings(capsys):
    text = help_text(["train"], capsys)
    assert "Team A learns with Appendix B's HAPPO settings (config.json: team_a_happo)" in text
    assert "Team B's overrides of Team A's HAPPO settings" in text


# ----------------------------------------------------------------- examples
def test_the_examples_answer_help_from_another_folder():
    done = subprocess.run([sys.executable, "replay_team_a.py", "--help"], cwd=EXAMPLES, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0 and "results/harl-ac-seed0" in done.stdout, done.stderr[-300:]


def test_the_examples_run_from_another_folder(capsys, monkeypatch):
    """Both examples, run in the examples folder: the replay finds the committed run from there."""
    monkeypatch.chdir(EXAMPLES)
    for script, argv in (("step_env.py", []), ("replay_team_a.py", ["--sea-state", "4"])):
        monkeypatch.setattr(sys, "argv", [script, *argv])
        runpy.run_path(os.path.join(EXAMPLES, script), run_name="__main__")
    out = capsys.readouterr().out
    assert "episodes ended: success 64, crash 0, timeout 0" in out
    assert re.search(r"\.\./results/harl-ac-seed0: Team A after 20,004,864 env steps", out)
    assert re.search(r"success: +\d+ of 16", out)


# ----------------------------------------------------------------- committed results
@pytest.fixture
def committed_run(tmp_path):
    """A git repository with a committed run folder (what prepare_run_folder and eval see)."""
    run = tmp_path / "results" / "old-run"
    run.mkdir(parents=True)
    for name in ("config.json", "progress.csv", "eval.csv"):
        (run / name).write_text("sea_state,episodes,checkpoint_step\n4,64,9\n" if name == "eval.csv" else "{}")
    git = ["git", "-c", "user.name=kit", "-c", "user.email=kit@example.org"]
    for cmd in (["init", "-q"], ["add", "."], ["commit", "-qm", "a run"]):
        subprocess.run(git + cmd, cwd=tmp_path, check=True, capture_output=True)
    return run


def test_a_committed_run_is_never_offered_to_overwrite(committed_run, tmp_path, capsys):
    assert exit_code(["train", "--out", str(committed_run), "--total-steps", "64", "--num-envs", "2"]) == 1
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert f"{committed_run} holds a committed run (git tracks it)" in line and "--overwrite" not in line, line
    assert f"cp -r {committed_run} runs/mine, then --resume runs/mine" in line
    with pytest.raises(FileExistsError) as refused:
        runs.refuse_replacing(str(committed_run / "eval.csv"), ["sea state 0"])
    assert "git tracks it" in str(refused.value) and "--overwrite" not in str(refused.value)
    assert f"give another --out, or work on a copy of the run (cp -r {committed_run} runs/mine)" in str(refused.value)
    copy = tmp_path / "copy"
    shutil.copytree(committed_run, copy)  # not tracked: the copy may be overwritten
    with pytest.raises(ValueError, match="start it again with --overwrite"):
        runs.prepare_run_folder(str(copy), overwrite=False)


@pytest.mark.skipif(not runs.committed(os.path.join(ROOT, "results", "harl-ac-seed0")),
                    reason="not a git checkout: nothing is committed")
def test_train_into_the_committed_default_run_says_how_to_copy_it(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    with pytest.raises(ValueError) as refused:
        runs.prepare_run_folder(os.path.join("results", "harl-ac-seed0"), overwrite=False)
    assert "--overwrite" not in str(refused.value)
    assert "cp -r results/harl-ac-seed0 runs/mine" in str(refused.value)


# ----------------------------------------------------------------- config.json of older runs
@pytest.mark.parametrize("run", ["dr-seed0", "harl-ac-seed0", "baseline-ss4-seed0"])
def test_committed_runs_load_with_team_a_s_settings_under_their_old_key(run, monkeypatch):
    """A committed config.json holds Team A's HAPPO settings as ``happo``: it loads unchanged, as
    --resume and reproduce read it, and a run written today names them ``team_a_happo``."""
    monkeypatch.chdir(ROOT)
    path = os.path.join("results", run)
    saved = runs.read_config_dict(path)
    assert "happo" in saved and "team_a_happo" not in saved
    cfg = runs.read_config(path)
    assert cfg.team_a_happo == config.happo_config_from_json(saved["happo"])
    assert cfg.team_a_happo.members == 1
    reproduce.check_run_config(path, cfg.variant, cfg.seed, cfg.num_envs)  # no error: the run asked for
    resumed, resume, _, _ = harlac.parse_train_args(["--resume", path, "--total-steps", str(cfg.total_steps)])
    assert resume and resumed.team_a_happo == cfg.team_a_happo and resumed.wind_happo == cfg.wind_happo
    written = json.loads(runs.config_to_json(cfg))
    assert "team_a_happo" in written and "happo" not in written
    assert runs.read_config_dict(path) == saved  # nothing rewritten


def test_the_committed_reproduction_has_nothing_left_to_run(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert exit_code(["reproduce", "--list-jobs"]) == 0  # the paper's three methods and the 2 x 2's two cells
    assert "0 of 25 jobs listed" in capsys.readouterr().err


def test_eval_without_a_run_folder_names_the_scripted_policy(capsys):
    """`eval` with no RUN_DIR says what it needs and that --policy scripted needs none."""
    assert exit_code(["eval"]) == 2
    line = one_line(capsys)
    assert "RUN_DIR is needed" in line and "--policy scripted" in line, line
