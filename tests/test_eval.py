"""`python harlac.py eval`: Sec. 4.3 evaluation on a tiny trained run, real PyBullet."""

import csv
import math
from collections import Counter

import numpy as np
import pytest

import catch_env as ce
import constants
import evaluation
import harlac
import runs
import scripted
import train


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    cfg, _, _, _ = harlac.parse_train_args(["--num-envs", "4", "--rollout-steps", "16", "--wind-decision-steps", "4", "--total-steps", "64",
                                         "--out", str(out)])
    train.train(cfg, progress=False)
    return out


def run_eval(run_dir, *extra):
    return harlac.eval_command([str(run_dir), "--episodes", "8", "--num-envs", "4", "--no-progress",
                                "--sea-states", "0", "5", *extra])


OUTCOMES = ("success", "crash", "timeout")


def record_steps(monkeypatch):
    """Make every ``CatchEnv.step`` keep a copy of its outcome info; returns {env: [step, ...]}
    (envs in the order they first stepped)."""
    log, step = {}, ce.CatchEnv.step

    def recording_step(env, actions):
        out = step(env, actions)
        _, _, term, trunc, info = out
        keep = ("success", "crash", "timeout", "crash_cause", "episode_length", "nonfinite")
        log.setdefault(env, []).append({"ended": term | trunc, **{k: info[k].copy() for k in keep}})
        return out

    monkeypatch.setattr(ce.CatchEnv, "step", recording_step)
    return log


def counted_outcomes(steps, quota):
    """From the recorded steps alone: checks that an episode's end carries exactly one of
    success / crash / timeout (none where no episode ended or the physics was not finite),
    and returns the outcome counts, crash-cause counts and success lengths of each env's
    first ``quota`` episodes. Also checks that the play stopped at the step where the last
    env finished its quota."""
    played = np.zeros(len(steps[0]["ended"]), dtype=int)
    outcomes, causes, lengths = Counter(), Counter(), []
    for t, s in enumerate(steps):
        assert (played < quota).any(), f"step {t + 1} played after every env had its {quota} episodes"
        flags = np.stack([s[k] for k in OUTCOMES])
        np.testing.assert_array_equal(flags.sum(0), s["ended"] & ~s["nonfinite"], err_msg=f"step {t + 1}")
        for i in np.flatnonzero(flags.any(0)):
            if played[i] < quota:
                outcome = OUTCOMES[int(flags[:, i].argmax())]
                outcomes[outcome] += 1
                if outcome == "crash":
                    causes[ce.CRASH_CAUSES[s["crash_cause"][i]]] += 1
                elif outcome == "success":
                    lengths.append(int(s["episode_length"][i]))
            played[i] += 1
    assert (played >= quota).all()
    return outcomes, causes, lengths


def assert_rates_are(r, outcomes, lengths):
    """A play_counted / eval row ``r`` holds the independently counted episodes' rates."""
    total = sum(outcomes.values())
    assert r["episodes"] == total
    assert {k: r[k] for k in OUTCOMES} == {k: pytest.approx(outcomes[k] / total) for k in OUTCOMES}
    if lengths:
        assert r["capture_time_s"] == pytest.approx(np.mean(lengths) * ce.CONTROL_DT_S)
    else:
        assert math.isnan(r["capture_time_s"])


def test_sea_state_sigmas_are_design_section_8():
    assert constants.SEA_STATE_SIGMA == {0: 0.0, 4: 4.0, 5: 7.0, 7: 16.0, 8: 25.0, 10: 40.0}


def test_eval_rates_are_the_first_episodes_of_each_env_and_repeat_with_the_seed(tiny_run, monkeypatch):
    """Each sea state's row holds the outcomes of each env's first ceil(8 / 4) = 2 episodes,
    as counted from the env's own step info (one outcome per ended episode); eval.csv gets
    the rows, and the same seed gives the same rows."""
    log = record_steps(monkeypatch)
    rows = run_eval(tiny_run, "--seed", "1")
    assert [r["sea_state"] for r in rows] == [0, 5] and [r["sigma"] for r in rows] == [0.0, 7.0]
    assert [env.sigma for env in log] == [0.0, 7.0]
    for r, steps in zip(rows, log.values()):
        outcomes, _, lengths = counted_outcomes(steps, quota=2)
        assert r["episodes"] == 8
        assert_rates_are(r, outcomes, lengths)
    monkeypatch.undo()
    with open(tiny_run / "eval.csv") as f:
        written = list(csv.DictReader(f))
    assert [int(r["episodes"]) for r in written] == [8, 8]
    np.testing.assert_equal(run_eval(tiny_run, "--seed", "1"), rows)  # NaN capture time == NaN


def test_load_policy_gives_means_or_training_draws(tiny_run):
    """The mean policy is the loaded actors' tanh(MLP(normalised obs)) (zero wind); the
    drawn one repeats with torch's seed and is not the mean."""
    import torch

    env = ce.CatchEnv(4, stage=1, method="dr", seed=0)
    obs = env.reset()
    env.close()
    mean, draws = runs.load_policy(tiny_run), runs.load_policy(tiny_run, deterministic=False)
    team, cfg, _ = runs.load_team(tiny_run, "A")
    assert cfg.team_a_happo.bounded_mean and cfg.team_a_happo.feature_norm  # the mean is tanh(MLP(normalised obs))
    for agent, actor in team.actors.items():  # the means are the checkpoint's actors'
        x = torch.as_tensor(obs[agent], dtype=torch.float32)
        with torch.no_grad():
            want = torch.tanh(actor.mean_net(actor.obs_norm.normalize(x)))
        np.testing.assert_allclose(mean(obs)[agent], want.numpy(), rtol=0, atol=1e-6)
    np.testing.assert_array_equal(mean(obs)["wind"], np.zeros((4, ce.WIND_ACT_DIM)))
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


def test_play_counted_counts_each_envs_first_episodes_and_their_crash_causes(monkeypatch):
    """The scripted controller at sea state 5 in 8 envs: the rates, the time to capture and
    each crash cause's share (DESIGN 4) are those of each env's first ceil(20 / 8) = 3
    episodes, as counted from the env's own step info; every crash has a cause (it crashes
    there, so the causes are exercised)."""
    log = record_steps(monkeypatch)
    env = ce.CatchEnv(8, stage=3, method="dr", seed=2, sigma=7.0)
    try:
        r = evaluation.play_counted(scripted.scripted_policy, env, 20)
    finally:
        env.close()
    outcomes, causes, lengths = counted_outcomes(log[env], quota=3)
    assert r["episodes"] == 24
    assert_rates_are(r, outcomes, lengths)
    assert outcomes["crash"] > 0 and causes["none"] == 0
    named = ce.CRASH_CAUSES[1:]
    assert {c: r[f"crash_{c}"] for c in named} == {c: pytest.approx(causes[c] / 24) for c in named}
