"""`python harlac.py eval`: Sec. 4.3 evaluation on a tiny trained run, real PyBullet."""

import csv

import numpy as np
import pytest

import constants
import evaluation
import harlac
import runs
import scripted
import train


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    cfg, _, _, _ = harlac.parse_train_args(["--num-envs", "4", "--rollout-steps", "16", "--total-steps", "64",
                                         "--out", str(out)])
    train.train(cfg, progress=False)
    return out


def run_eval(run_dir, *extra):
    return harlac.eval_command([str(run_dir), "--episodes", "8", "--num-envs", "4", "--no-progress",
                                "--sea-states", "0", "5", *extra])


def test_sea_state_sigmas_are_design_section_8():
    assert constants.SEA_STATE_SIGMA == {0: 0.0, 4: 4.0, 5: 7.0, 7: 16.0, 8: 25.0, 10: 40.0}


def test_eval_rates_sum_to_one_and_repeat_with_the_seed(tiny_run):
    rows = run_eval(tiny_run, "--seed", "1")
    assert [r["sea_state"] for r in rows] == [0, 5] and [r["sigma"] for r in rows] == [0.0, 7.0]
    for r in rows:
        assert r["episodes"] == 8
        assert r["success"] + r["crash"] + r["timeout"] == pytest.approx(1.0)
    with open(tiny_run / "eval.csv") as f:
        written = list(csv.DictReader(f))
    assert [int(r["episodes"]) for r in written] == [8, 8]
    np.testing.assert_equal(run_eval(tiny_run, "--seed", "1"), rows)  # NaN capture time == NaN


def test_load_policy_gives_means_or_training_draws(tiny_run):
    import torch

    import catch_env as ce

    env = ce.CatchEnv(4, stage=1, method="dr", seed=0)
    obs = env.reset()
    env.close()
    mean, draws = runs.load_policy(tiny_run), runs.load_policy(tiny_run, deterministic=False)
    np.testing.assert_array_equal(mean(obs)["drone"], mean(obs)["drone"])
    torch.manual_seed(0)
    first = draws(obs)
    torch.manual_seed(0)
    np.testing.assert_array_equal(draws(obs)["arm"], first["arm"])  # the draws repeat with torch's seed
    for agent in ("drone", "arm"):  # and are not the means: the initial std is exp(-0.5)
        assert np.abs(first[agent] - mean(obs)[agent]).mean() > 0.1


def test_scripted_reference_row(tmp_path):
    rows = harlac.eval_command(["--policy", "scripted", "--out", str(tmp_path), "--episodes", "8",
                                "--num-envs", "4", "--sea-states", "0", "--no-progress"])
    assert rows[0]["success"] == 1.0 and rows[0]["capture_time_s"] >= 3.0  # 150 steps held


def test_unknown_sea_state_and_missing_checkpoint_are_one_line_errors(tmp_path, capsys):
    with pytest.raises(SystemExit):
        harlac.eval_command([str(tmp_path), "--sea-states", "6"])
    assert "invalid choice: 6" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        harlac.eval_command([str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert "checkpoint.pt is missing" in err[-1]
    with pytest.raises(ValueError, match="unknown sea state"):
        evaluation.evaluate_sea_state(None, 6, 1, 1, 0)


def test_play_writes_a_gif_with_a_frame_every_two_steps(tiny_run, capsys):
    """`harlac.py play`: one episode of the tiny run's policy, rendered headless; the GIF holds one
    frame per FRAME_EVERY control steps of the episode, at the scene's image size."""
    import math

    from PIL import Image

    import replay

    gif = tiny_run / "play.gif"
    assert harlac.main(["play", str(tiny_run), "--sea-state", "4", "--gif", str(gif)]) == 0
    out = capsys.readouterr().out
    length = int(out.split("after ")[1].split(" steps")[0])
    assert 1 <= length <= 250
    with Image.open(gif) as im:
        assert im.n_frames == math.ceil(length / replay.FRAME_EVERY)
        assert im.size == replay.IMAGE_SIZE
        im.seek(im.n_frames // 2)
        frame = np.asarray(im.convert("RGB"))
    assert frame.std() > 10  # a rendered scene, not a blank image


def test_play_an_old_or_missing_checkpoint_is_a_one_line_error(tmp_path, capsys):
    with pytest.raises(SystemExit):
        harlac.main(["play", str(tmp_path)])
    assert "checkpoint.pt is missing" in capsys.readouterr().err


def test_play_counted_splits_the_crashes_by_cause_and_counts_the_quota():
    """The scripted controller at sea state 5 in 8 envs: 3 episodes each (quota ceil(20 / 8)),
    and the crash causes' shares add up to the crash rate (it crashes there: DESIGN 4's
    'arm' cause, mostly)."""
    import catch_env as ce

    env = ce.CatchEnv(8, stage=3, method="dr", seed=2, sigma=7.0)
    try:
        r = evaluation.play_counted(scripted.scripted_policy, env, 20)
    finally:
        env.close()
    assert r["episodes"] == 24
    assert r["success"] + r["crash"] + r["timeout"] == pytest.approx(1.0)
    causes = [r[f"crash_{c}"] for c in ce.CRASH_CAUSES[1:]]
    assert sum(causes) == pytest.approx(r["crash"]) and r["crash"] > 0
    assert all(round(x * 24) == pytest.approx(x * 24) for x in causes)  # whole episodes
