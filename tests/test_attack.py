"""`harlac.py attack` and `harlac.py sweep`: the scripted winds, and both commands end to end on
a tiny trained run, real PyBullet."""

import os

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import adversary
import attack
import attack_rows
import catch_env as ce
import config
import harlac
import runs
import sweep
from wind import target_wind

vectors = arrays(float, (4, 3), elements=st.floats(-50.0, 50.0).filter(lambda x: x == 0 or abs(x) > 1e-150))


def wind_obs(goal_delta, vel):
    obs = np.zeros((len(goal_delta), ce.WIND_OBS_DIM))
    obs[:, ce.WIND_OBS["goal_delta"]] = goal_delta
    obs[:, ce.WIND_OBS["drone_lin_vel"]] = vel
    return {"wind": obs}


@given(vectors, vectors)
def test_scripted_winds_push_away_from_the_goal_and_along_the_velocity(goal_delta, vel):
    """push-away is -3 unit(goal_delta), push-along-velocity 3 unit(drone_lin_vel); a zero
    vector gives no push."""
    obs = wind_obs(goal_delta, vel)
    away, along = attack.push_away(obs), attack.push_along_velocity(obs)
    for a, v, sign in ((away, goal_delta, -1.0), (along, vel, 1.0)):
        n = np.linalg.norm(v, axis=1)
        moving = n > 0
        np.testing.assert_allclose(np.linalg.norm(a[moving], axis=1), 3.0, rtol=1e-9)
        np.testing.assert_allclose(a[moving], sign * 3.0 * v[moving] / n[moving, None], rtol=1e-9, atol=1e-12)
        assert (a[~moving] == 0).all()


def test_a_scripted_push_saturates_its_large_components():
    """The env clips a wind action to [-1, 1]: a push of 3 along an axis is a full action, and
    its target wind is V_max tanh(1) on that axis, away from the goal."""
    obs = wind_obs(np.array([[2.0, 0.0, 0.0], [0.0, 0.0, -0.5]]), np.array([[0.0, 1.0, 0.0], [1.0, 1.0, 0.0]]))
    away = np.clip(attack.push_away(obs), -1, 1)
    np.testing.assert_array_equal(away, [[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    along = np.clip(attack.push_along_velocity(obs), -1, 1)
    np.testing.assert_allclose(along, [[0.0, 1.0, 0.0], [1.0, 1.0, 0.0]])
    np.testing.assert_allclose(target_wind(away, 13.0)[0], [-13.0 * np.tanh(1.0), 0.0, 0.0])


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    assert harlac.main(["train", "--num-envs", "4", "--rollout-steps", "16", "--wind-decision-steps", "4",
                        "--total-steps", "64",
                        "--out", str(out), "--no-progress"]) == 0
    return out


def test_attack_end_to_end_writes_every_wind_and_the_fresh_agents_curve(tiny_run, tmp_path):
    out = tmp_path / "attack"
    code = harlac.main(["attack", str(tiny_run), "--steps", "128", "--episodes", "4", "--num-envs", "4",
                        "--sigma", "7", "--out", str(out), "--no-progress"])
    assert code == 0
    rows = runs.read_csv(out / "attack.csv")
    assert [r["wind"] for r in rows] == [*attack.WINDS, attack.WORST_CORNER]
    worst = rows[-1]  # the corner that left the least success, the first such in CORNERS' order
    corners = [r for r in rows if r["wind"] in adversary.CORNERS]
    assert worst["corner"] == min(corners, key=lambda r: float(r["success"]))["wind"]
    assert {k: v for k, v in worst.items() if k not in ("wind", "corner")} == \
        {k: v for k, v in next(r for r in corners if r["wind"] == worst["corner"]).items() if k not in ("wind", "corner")}
    for r in rows:
        assert int(r["episodes"]) == 4 and float(r["sigma"]) == 7.0
        counts = [round(float(r[k]) * 4) for k in ("success", "crash", "timeout")]
        assert sum(counts) == 4
    curve = runs.read_csv(out / "attack_progress.csv")
    assert [int(r["env_step"]) for r in curve] == [64, 128]  # 4 envs x 16 steps per iteration
    assert all(0 <= float(r["wind_saturated"]) <= 1 and float(r["wind_spread"]) >= 0 for r in curve)
    steps = runs.trained_steps(str(tiny_run))
    assert attack_rows.attack_covers(str(tiny_run), steps, 7.0, 4, 128, out=str(out))  # what reproduce asks of it
    replay = tmp_path / "replay"  # the saved fresh agent, played again without training: the same row
    assert harlac.main(["attack", str(tiny_run), "--fresh-wind", str(out / attack.FRESH_WIND), "--winds", "fresh",
                        "--episodes", "4", "--num-envs", "4", "--sigma", "7", "--out", str(replay),
                        "--no-progress"]) == 0
    assert runs.read_csv(replay / "attack.csv") == [r for r in rows if r["wind"] == "fresh"]
    assert not (replay / "attack_progress.csv").exists()
    for asked in [(steps + 1, 7.0, 4, 128), (steps, 4.0, 4, 128), (steps, 7.0, 5, 128), (steps, 7.0, 4, 192)]:
        assert not attack_rows.attack_covers(str(tiny_run), *asked, out=str(out))


def test_attack_plays_under_the_runs_wind_model_or_a_named_one_beside_it(tmp_path):
    """attack blows every wind but dr through the run's own authority (its config.json's
    wind_tau_mean_s, wind_a_max_mps2) unless --tau-mean / --a-max name another; each row names
    its model, and rows of two models live side by side in one attack.csv, each read by its own."""
    run = tmp_path / "run"
    assert harlac.main(["train", "--num-envs", "4", "--rollout-steps", "16", "--wind-decision-steps", "4",
                        "--total-steps", "64", "--wind-tau-mean-s", "1.0", "--wind-a-max-mps2", "8",
                        "--out", str(run), "--no-progress"]) == 0
    assert runs.read_config(str(run)).wind_tau_mean_s == 1.0 and attack_rows.run_authority(str(run)) == (1.0, 8.0)
    common = ["--winds", "corner+++", "zero", "--episodes", "4", "--num-envs", "4", "--sigma", "7", "--no-progress"]
    assert harlac.main(["attack", str(run), *common]) == 0
    assert harlac.main(["attack", str(run), *common, "--tau-mean", "0.5", "--a-max", "16"]) == 0
    rows = runs.read_csv(run / "attack.csv")
    assert sorted((r["wind"], r["tau_mean_s"], r["a_max_mps2"]) for r in rows) == [
        ("corner+++", "0.5", "16.0"), ("corner+++", "1.0", "8.0"), ("zero", "0.5", "16.0"), ("zero", "1.0", "8.0")]
    steps = runs.trained_steps(str(run))
    own = attack_rows.played_rows(str(run), steps, 7.0, 4, 0)
    named = attack_rows.played_rows(str(run), steps, 7.0, 4, 0, wind_model=(0.5, 16.0))
    assert {r["tau_mean_s"] for r in own} == {"1.0"} and {r["tau_mean_s"] for r in named} == {"0.5"}
    with pytest.raises(SystemExit) as e:  # a one-line error naming the flag
        harlac.main(["attack", str(run), *common, "--tau-mean", "0"])
    assert e.value.code == 2


def test_an_attack_csv_row_without_the_wind_models_columns_was_played_under_the_defaults():
    """Rows written before attack.csv named the wind model count as the kit's default model, so the
    committed runs' attacks are read as they were."""
    old = {"checkpoint_step": "10", "sigma": "7.0", "wind": "zero"}
    assert attack_rows.authority(old) == (4.0, 4.0) == attack_rows.authority({**old, "tau_mean_s": ""})
    assert attack_rows.row_key(old) == (10, 7.0, (4.0, 4.0), "zero")


def test_attack_of_a_run_without_a_wind_agent_leaves_out_the_learned_row(tmp_path, capsys):
    run = tmp_path / "dr"
    assert harlac.main(["train", "--method", "dr", "--num-envs", "4", "--rollout-steps", "16", "--total-steps", "64",
                        "--out", str(run), "--no-progress"]) == 0
    rows, stopped = attack.attack(str(run), steps=64, episodes=4, num_envs=4, winds=("zero", "learned"),
                                  progress=False)
    assert not stopped and [r["wind"] for r in rows] == ["zero"]
    assert "no wind agent" in capsys.readouterr().out


def test_the_fresh_wind_learns_and_team_a_does_not(tiny_run, monkeypatch):
    """Only Team B is updated while the fresh wind trains, and its actor moves away from
    where it started; Team A acts at its means and keeps the run's parameters."""
    import torch

    import trainer

    updated, start, real_update = [], {}, trainer.happo_update

    def recording_update(team, batch, gen, trainable=None):
        updated.append(team.name)
        start.setdefault(team.name, [p.detach().clone() for p in team.actors["wind"].parameters()])
        return real_update(team, batch, gen, trainable)

    monkeypatch.setattr(trainer, "happo_update", recording_update)
    actor, rows = attack.train_fresh_wind(str(tiny_run), None, 7.0, 128, 4, 0, progress=False)
    assert updated == ["B", "B"] and len(rows) == 2
    assert any(not torch.equal(p, q) for p, q in zip(actor.parameters(), start["B"]))


def test_attack_of_nothing_played_writes_and_says_nothing(tmp_path, capsys):
    run = tmp_path / "dr"
    assert harlac.main(["train", "--method", "dr", "--num-envs", "4", "--rollout-steps", "16", "--total-steps", "64",
                        "--out", str(run), "--no-progress"]) == 0
    capsys.readouterr()
    assert harlac.main(["attack", str(run), "--winds", "learned", "--out", str(tmp_path / "a"), "--no-progress"]) == 0
    assert "wrote" not in capsys.readouterr().out


def test_sweep_end_to_end_covers_the_grid_in_order(tiny_run, tmp_path, capsys):
    """Without a bar, sweep says first what it plays and roughly how long it takes, then a line
    a sigma with its rates as written."""
    out = tmp_path / "sweep.csv"
    assert harlac.main(["sweep", str(tiny_run), "--sigma", "0", "16", "--v-max", "6", "20", "--episodes", "4",
                        "--num-envs", "4", "--out", str(out), "--no-progress"]) == 0
    rows = runs.read_csv(out)
    assert [(float(r["sigma"]), float(r["v_max"])) for r in rows] == [(0, 6), (0, 20), (16, 6), (16, 20)]
    printed = capsys.readouterr().out.splitlines()
    assert printed[0] == ("sweep 1 run(s) over 2 sigma(s) x 2 V_max cap(s), 4 episodes a point: 16 episodes, "
                          "roughly 1 s on one core")
    for line, sigma in zip(printed[1:3], ("0", "16")):
        assert line == (f"  {os.path.normpath(tiny_run)}, sigma {sigma}: success "
                        + " / ".join(f"{float(r['success']):.3f}" for r in rows if float(r["sigma"]) == float(sigma))
                        + " at V_max 6 / 20 m/s")
    assert printed[3] == f"wrote {out}: 4 rows"
    assert all(r["method"] == "harl-ac" and int(r["episodes"]) == 4 for r in rows)
    steps = runs.trained_steps(str(tiny_run))
    assert {r["checkpoint_step"] for r in rows} == {str(steps)}
    assert sweep.sweep_covers(str(tiny_run), steps, [0, 16], [6, 20], 4, path=str(out))
    for asked in [(steps + 1, [0, 16], [6, 20], 4), (steps, [0, 7], [6, 20], 4), (steps, [0, 16], [6, 20], 8)]:
        assert not sweep.sweep_covers(str(tiny_run), *asked, path=str(out))
    from PIL import Image

    from figures.common import MissingResults
    from figures.robustness import robustness

    png = robustness(str(out), str(tmp_path / "figs"))
    with Image.open(png) as im:
        assert im.size[0] > 1.5 * im.size[1]  # two panels (one per sigma) side by side
    with pytest.raises(MissingResults, match="harlac.py sweep"):
        robustness(str(tmp_path / "none.csv"), str(tmp_path / "figs"))


def test_the_sweep_cap_replaces_stage_3s_v_max_only():
    c = sweep.wind_with_cap(21.0)
    assert c.v_max(3) == 21.0 and c.v_max(2) == 10.0 and c.tau_s == 4.0
    env = ce.CatchEnv(2, stage=3, method="dr", seed=0, sigma=400.0, wind_constants=c)
    try:
        obs = env.reset()
        speeds = []
        for _ in range(20):
            obs, *_, info = env.step({"drone": np.zeros((2, 4)), "arm": np.zeros((2, 6))})
            speeds.append(np.linalg.norm(info["wind"], axis=1))
        assert np.max(speeds) == pytest.approx(21.0) and np.max(speeds) > 13.0  # the clamp moved
    finally:
        env.close()


def test_a_member_wind_is_that_member_alone_in_every_env(tiny_run, tmp_path, capsys):
    """learned-m<k> plays member k of the run's wind population in every env: its means are the
    member's own actor's at every state (the population's ``learned`` row mixes the members, env
    i by member i % 3); fresh-m<k> plays the fresh agent saved beside attack.csv; a member the
    population lacks is a one-line error naming the flag."""
    out = tmp_path / "members"
    common = ["--episodes", "4", "--num-envs", "4", "--sigma", "7", "--out", str(out), "--no-progress"]
    assert harlac.main(["attack", str(tiny_run), "--winds", "learned-m1", "fresh", "fresh-m2", "--steps", "64",
                        *common]) == 0
    rows = {r["wind"]: r for r in runs.read_csv(out / "attack.csv")}
    assert set(rows) == {"learned-m1", "fresh", "fresh-m2"}
    assert rows["learned-m1"]["wind_member_means"] == ""  # one member: no per-member split
    actor = runs.load_team(str(tiny_run), "B")[0].actors["wind"]
    wind = attack.actor_wind(actor, member=1)
    obs = np.random.default_rng(0).normal(size=(5, ce.WIND_OBS_DIM))
    import torch
    with torch.no_grad():
        own = actor.members[1].mean(actor.split(torch.as_tensor(np.hstack([obs, np.tile([0, 1, 0], (5, 1))]),
                                                              dtype=torch.float32))[0], normalized=True)
    np.testing.assert_allclose(wind({"wind": obs}), own.numpy(), rtol=1e-6, atol=1e-7)
    with pytest.raises(SystemExit) as e:
        harlac.main(["attack", str(tiny_run), "--winds", "learned-m3", *common])
    assert e.value.code == 1
    assert "--winds learned-m3: the run's wind population has 3 member(s)" in capsys.readouterr().err
    assert adversary.member_wind("learned-m3") == ("learned", 3) and adversary.member_wind("corner+++") is None


def test_a_fresh_population_of_its_own_size_is_trained_saved_and_played(tiny_run, tmp_path, capsys):
    """``--fresh-members K``: the fresh wind is a population of K whatever the run's (3), saved
    with K, played env i by member i % K, and each member alone (fresh-m<k>, k < K); a member
    it lacks is a one-line error naming the flag."""
    out = tmp_path / "fresh5"
    common = ["--episodes", "4", "--num-envs", "4", "--sigma", "7", "--out", str(out), "--no-progress"]
    assert harlac.main(["attack", str(tiny_run), "--winds", "fresh", "fresh-m4", "--steps", "64",
                        "--fresh-members", "5", *common]) == 0
    rows = {r["wind"]: r for r in runs.read_csv(out / "attack.csv")}
    assert set(rows) == {"fresh", "fresh-m4"}
    assert len(rows["fresh"]["wind_member_means"].split("|")) == 5  # the population's 5 members played
    actor, facts = attack.load_fresh_wind(str(out / adversary.FRESH_WIND), config.team_happo(runs.read_config(str(tiny_run)), "B"))
    assert facts["members"] == 5 and attack.actor_members(actor) == 5 == len(actor.members)
    with pytest.raises(SystemExit) as e:  # the saved agent's own size, not the run's
        harlac.main(["attack", str(tiny_run), "--winds", "fresh-m5", "--fresh-wind", str(out / adversary.FRESH_WIND),
                     *common])
    assert e.value.code == 1
    assert "--winds fresh-m5: the fresh wind population has 5 member(s)" in capsys.readouterr().err


@pytest.mark.parametrize("mean_scale", [None, 1.1])
def test_a_fresh_population_started_on_the_corners_learns_from_them(tiny_run, tmp_path, mean_scale):
    """``--fresh-init corners``: the fresh population's members start on the 8 corners
    (``HAPPOConfig.member_init``) and a short training leaves each member on its own corner; the
    file says where they started. With ``--fresh-mean-scale 1.1`` the means lie past the box's
    edge at most states (the env plays the corner itself there), and the file's scale is the one
    the loaded actor plays."""
    out = tmp_path / "corners"
    scale = ["--fresh-mean-scale", str(mean_scale)] if mean_scale else []
    assert harlac.main(["attack", str(tiny_run), "--winds", "fresh", "--steps", "64", "--fresh-members", "8",
                        "--fresh-init", "corners", "--episodes", "4", "--num-envs", "8", "--sigma", "7",
                        "--out", str(out), "--no-progress", *scale]) == 0
    actor, facts = attack.load_fresh_wind(str(out / adversary.FRESH_WIND),
                                          config.team_happo(runs.read_config(str(tiny_run)), "B"))
    assert facts["members"] == 8 and facts["member_init"] == "corners"
    assert facts["mean_scale"] == (mean_scale or 1.0)
    obs = np.random.default_rng(1).normal(size=(16, ce.WIND_OBS_DIM))
    means = np.stack([attack.actor_wind(actor, member=k)({"wind": obs}) for k in range(8)])  # (8, 16, 3)
    corners = np.array(list(adversary.CORNERS.values()))  # (8, 3)
    assert (np.sign(means) == corners[:, None, :]).all() and (np.abs(means) > 0.8).all()
    if mean_scale:  # past the edge at most states (the tiny run's normaliser takes some inputs far out)
        assert np.median(np.abs(means)) > 1.0 and (np.abs(means) <= mean_scale).all()
    else:
        assert (np.abs(means) < 1.0).all()
