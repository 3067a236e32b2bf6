"""`python harlac.py train` end to end on a tiny budget: the real loop, real PyBullet."""

import csv
import importlib
import json
import os
import subprocess
import sys

import numpy as np
import pytest
import torch

import catch_env as ce
import config
import harlac
import openmp
import progress
import runs
import train
import trainer as trainer_module  # the module (tests name their Trainer `trainer`)
from curriculum import StageCurriculum

TINY = ["--num-envs", "4", "--rollout-steps", "16", "--wind-decision-steps", "4", "--checkpoint-every", "1"]


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def run(out, *extra):
    cfg, resume, progress, overwrite = harlac.parse_train_args(TINY + ["--out", str(out), *extra])
    return train.train(cfg, resume=resume, progress=False, overwrite=overwrite)


def without_timing(rows):
    return [{k: v for k, v in r.items() if k not in progress.TIMING_KEYS} for r in rows]


def test_critic_obs_is_drone_then_arm_for_team_a_and_wind_for_team_b():
    """Sec. 3.1: Team A's critic sees the 60-D drone ++ arm obs, Team B's the 19-D wind obs."""
    obs = {"drone": np.full((2, 23), 1.0), "arm": np.full((2, 37), 2.0), "wind": np.full((2, 19), 3.0)}
    c = config.critic_obs(obs)
    assert c["A"].shape == (2, 60) and c["B"].shape == (2, 19)
    assert (c["A"][:, :23] == 1).all() and (c["A"][:, 23:] == 2).all() and (c["B"] == 3).all()


def test_trainer_update_trains_the_drone_alone_in_stage_0(tmp_path):
    """Sec. 3.4: in stage 0 the arm is frozen and only the drone (and Team A's critic) learn;
    the wind agent learns only where its wind blows (stages 2-3). From stage 2 all do."""
    cfg = config.TrainConfig(num_envs=4, rollout_steps=16, total_steps=64, out=str(tmp_path), wind_decision_steps=4)
    trainer = train.Trainer(cfg)
    try:
        for stage, learners in ((0, {"drone"}), (2, {"drone", "arm", "wind"})):
            trainer.stage = stage
            obs = trainer.env.set_stage(stage)
            before = {a: [p.detach().clone() for p in actor.parameters()]
                      for team in trainer.teams.values() for a, actor in team.actors.items()}
            batch, _, _ = trainer.rollout(obs)
            trainer.update(batch)
            changed = {a for team in trainer.teams.values() for a, actor in team.actors.items()
                       if any(not torch.equal(p, q) for p, q in zip(actor.parameters(), before[a]))}
            assert changed == learners, f"stage {stage}"
    finally:
        trainer.env.close()


def test_train_writes_the_run_folder(tmp_path):
    run(tmp_path, "--total-steps", "192", "--method", "harl-ac")
    names = set(os.listdir(tmp_path))
    assert {"config.json", "progress.csv", "checkpoint.pt"} <= names
    with open(tmp_path / "config.json") as f:
        cfg = json.load(f)
    assert cfg["method"] == "harl-ac" and cfg["num_envs"] == 4 and cfg["team_a_happo"]["clip"] == 0.2
    rows = read_csv(tmp_path / "progress.csv")
    assert [int(r["iteration"]) for r in rows] == [1, 2, 3]
    assert [int(r["env_step"]) for r in rows] == [64, 128, 192]
    assert set(progress.PROGRESS_KEYS) == set(rows[0])
    state = torch.load(tmp_path / "checkpoint.pt", weights_only=True)
    assert state["iteration"] == 3 and state["env_step"] == 192


def test_same_seed_same_progress(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    run(a, "--total-steps", "256", "--seed", "3")
    run(b, "--total-steps", "256", "--seed", "3")
    rows_a, rows_b = read_csv(a / "progress.csv"), read_csv(b / "progress.csv")
    assert len(rows_a) == 4 and without_timing(rows_a) == without_timing(rows_b)
    c = tmp_path / "c"
    run(c, "--total-steps", "256", "--seed", "4")
    assert without_timing(read_csv(c / "progress.csv")) != without_timing(rows_a)


def test_resume_continues_without_losing_or_repeating_iterations(tmp_path):
    run(tmp_path, "--total-steps", "128")
    trainer = run(tmp_path, "--resume", str(tmp_path), "--total-steps", "256")
    rows = read_csv(tmp_path / "progress.csv")
    assert [int(r["iteration"]) for r in rows] == [1, 2, 3, 4]
    assert trainer.iteration == 4 and trainer.env_step == 256


def test_resume_carries_the_runs_clock_on(tmp_path):
    """wall_s is the run's own clock: a resumed run adds its time to that of the rows it keeps
    (here the kept rows say 1,000 s, so every new row must say more)."""
    run(tmp_path, "--total-steps", "128")
    rows = read_csv(tmp_path / "progress.csv")
    for r in rows:
        r["wall_s"] = str(1000.0 + float(r["wall_s"]))
    with open(tmp_path / "progress.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    run(tmp_path, "--resume", str(tmp_path), "--total-steps", "256")
    wall = [float(r["wall_s"]) for r in read_csv(tmp_path / "progress.csv")]
    assert wall[2] > wall[1] > 1000.0 and wall[3] > wall[2]


def test_resume_with_another_config_is_a_clear_error(tmp_path, capsys):
    run(tmp_path, "--total-steps", "64")
    with pytest.raises(SystemExit):
        harlac.parse_train_args(TINY + ["--resume", str(tmp_path), "--seed", "9"])
    assert "seed" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        harlac.parse_train_args(["--resume", str(tmp_path / "nothing")])


def test_bad_flags_are_clear_errors(capsys):
    with pytest.raises(SystemExit):
        harlac.parse_train_args(["--method", "ppo"])
    with pytest.raises(SystemExit):
        harlac.parse_train_args(["--num-envs", "0"])
    assert "num-envs" in capsys.readouterr().err


@pytest.mark.parametrize("method", ["dr", "baseline-ss4"])
def test_other_methods_run(tmp_path, method):
    trainer = run(tmp_path, "--total-steps", "64", "--method", method)
    assert set(trainer.teams) == {"A"}
    rows = read_csv(tmp_path / "progress.csv")
    assert rows[0]["stage"] == ("3" if method == "baseline-ss4" else "0")


def test_ctrl_c_saves_the_last_complete_iteration(tmp_path):
    """One Ctrl-C (SIGINT) finishes the iteration in progress, saves it, and returns."""
    import signal
    import threading

    before = signal.getsignal(signal.SIGINT)  # default, or SIG_IGN when pytest runs in the background
    timer = threading.Timer(3.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        trainer = run(tmp_path, "--total-steps", "10000000")
    finally:
        timer.cancel()
    assert 0 < trainer.env_step < 10_000_000
    rows = read_csv(tmp_path / "progress.csv")
    state = torch.load(tmp_path / "checkpoint.pt", weights_only=True)
    assert state["iteration"] == trainer.iteration == int(rows[-1]["iteration"]) == len(rows)
    assert not state.get(runs.POLICY_ONLY) and "opt_drone" in state["teams"]["A"]  # what --resume needs
    assert signal.getsignal(signal.SIGINT) is before  # handler restored
    assert trainer.stopped  # so that `harlac.py train` exits with 130, not 0


def test_stop_when_ends_a_run_before_its_budget_keeping_what_resume_needs(tmp_path):
    """An experiment's own end (``stop_when``) stops after the iteration that meets it, as a
    Ctrl-C does: a full checkpoint, and ``stopped``; --resume then carries on to the budget."""
    cfg, _, _, _ = harlac.parse_train_args(TINY + ["--out", str(tmp_path), "--total-steps", "256"])
    trainer = train.train(cfg, progress=False, stop_when=lambda t: t.env_step >= 128)
    assert trainer.env_step == 128 and trainer.stopped
    state = torch.load(tmp_path / "checkpoint.pt", weights_only=True)
    assert not state.get(runs.POLICY_ONLY) and "opt_drone" in state["teams"]["A"]
    assert run(tmp_path, "--resume", str(tmp_path)).env_step == 256


def test_a_fresh_run_refuses_a_folder_that_holds_a_run(tmp_path, capsys):
    """A finished run is never appended to by accident; --overwrite starts it again."""
    run(tmp_path, "--total-steps", "128")
    assert read_csv(tmp_path / "transitions.csv") == []  # a header even without a stage change
    assert harlac.main(["train", *TINY, "--total-steps", "64", "--out", str(tmp_path), "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert "already holds a run" in err and "--resume" in err and len(err.strip().splitlines()) == 1
    assert len(read_csv(tmp_path / "progress.csv")) == 2  # untouched
    run(tmp_path, "--total-steps", "64", "--overwrite")
    assert [int(r["iteration"]) for r in read_csv(tmp_path / "progress.csv")] == [1]


def test_resume_of_an_older_checkpoint(tmp_path, capsys):
    """A checkpoint without exposure histograms resumes (they restart empty, with a note);
    one whose networks do not fit this version is a one-line error."""
    run(tmp_path, "--total-steps", "64")
    path = tmp_path / "checkpoint.pt"
    state = torch.load(path, weights_only=True)
    del state["exposure"]
    torch.save(state, path)
    trainer = run(tmp_path, "--resume", str(tmp_path), "--total-steps", "128")
    assert trainer.env_step == 128 and "no exposure histograms" in capsys.readouterr().err
    state = torch.load(path, weights_only=True)
    actor = state["teams"]["A"]["actor_drone"]
    state["teams"]["A"]["actor_drone"] = {k.replace("mean_net", "mean"): v for k, v in actor.items()}
    torch.save(state, path)
    code = harlac.main(["train", "--resume", str(tmp_path), "--total-steps", "192", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 1 and "does not fit this version" in err and len(err.strip().splitlines()) == 1


def test_crash_causes_add_up_to_the_crash_rate(tmp_path):
    run(tmp_path, "--total-steps", "640")
    checked = 0
    for r in read_csv(tmp_path / "progress.csv"):
        if r["crash"] not in ("", "nan"):
            causes = sum(float(r[k]) for k in progress.CRASH_KEYS)
            assert causes == pytest.approx(float(r["crash"]))
            assert float(r["success"]) + float(r["crash"]) + float(r["timeout"]) == pytest.approx(1.0)
            checked += float(r["crash"]) > 0
    assert checked > 0  # an untrained drone crashes: the split was exercised


def test_resume_trains_in_the_folder_given_even_when_moved(tmp_path):
    import shutil

    run(tmp_path / "a", "--total-steps", "64")
    shutil.move(str(tmp_path / "a"), str(tmp_path / "b"))
    trainer = run(tmp_path / "b", "--resume", str(tmp_path / "b"), "--total-steps", "128")
    assert trainer.env_step == 128 and not (tmp_path / "a").exists()
    assert [int(r["iteration"]) for r in read_csv(tmp_path / "b" / "progress.csv")] == [1, 2]


def test_actor_inputs_default_is_design_layout_and_option_appends_the_ee_velocity():
    """DESIGN 3 by default (the very obs); with the option the drone reads 23 + 3 numbers,
    the last three the arm's observed end-effector linear velocity."""
    rng = np.random.default_rng(0)
    obs = {"drone": rng.normal(size=(3, 23)), "arm": rng.normal(size=(3, 37)), "wind": rng.normal(size=(3, 19))}
    assert config.actor_inputs(obs) is obs
    wide = config.actor_inputs(obs, True)
    assert wide["drone"].shape == (3, 26) and wide["arm"] is obs["arm"] and wide["wind"] is obs["wind"]
    np.testing.assert_array_equal(wide["drone"][:, :23], obs["drone"])
    np.testing.assert_array_equal(wide["drone"][:, 23:], obs["arm"][:, ce.ARM_OBS["ee_lin_vel"]])
    assert config.team_a_agents(True)["drone"] == (26, 4) and config.team_a_agents()["drone"] == (23, 4)


def test_drone_sees_ee_velocity_trains_resumes_and_evaluates(tmp_path):
    """The switch reaches config.json, a resume keeps it, the run folder loads as a 26-D drone
    actor (the arm's stays 37-D), and eval plays it (its 4 episodes)."""
    import evaluation

    run(tmp_path, "--total-steps", "128", "--drone-sees-ee-velocity")
    with open(tmp_path / "config.json") as f:
        assert json.load(f)["drone_sees_ee_velocity"] is True
    cfg, resume, _, _ = harlac.parse_train_args(["--resume", str(tmp_path), "--total-steps", "192"])
    assert resume and cfg.drone_sees_ee_velocity
    train.train(cfg, resume=True, progress=False)
    team, _, _ = runs.load_team(str(tmp_path), "A")
    inputs = {a: (actor.mean_net[0].in_features, actor.obs_norm.mean.numel()) for a, actor in team.actors.items()}
    assert inputs == {"drone": (26, 26), "arm": (37, 37)}
    policy = runs.load_policy(str(tmp_path))
    r = evaluation.evaluate_sea_state(policy, 4, episodes=4, num_envs=4, seed=0)
    assert r["episodes"] == 4
    state = torch.load(tmp_path / "checkpoint.pt", weights_only=True)
    assert state["teams"]["A"]["actor_drone"]["mean_net.0.weight"].shape == (128, 26)


def test_critic_sees_clock_trains_resumes_and_evaluates(tmp_path):
    """The switch widens both critics by the episode clock (62-D, 21-D), which the rollout
    reads for each observation: 0 at an episode's start, + 1/250 a step until it ends; the
    resumed run folder loads as those critics, and eval plays its policy (its 4 episodes)."""
    import evaluation

    obs = {"drone": np.zeros((2, 23)), "arm": np.zeros((2, 37)), "wind": np.zeros((2, 19))}
    c = config.critic_obs(obs, np.full((2, 2), 0.5))
    assert c["A"].shape == (2, 62) and c["B"].shape == (2, 21) and (c["A"][:, 60:] == 0.5).all()
    assert config.critic_dims(True) == {"A": 62, "B": 21} and config.critic_dims() == {"A": 60, "B": 19}

    run(tmp_path, "--total-steps", "128", "--critic-sees-clock", "--wind-happo", "members=1")  # one wind agent
    with open(tmp_path / "config.json") as f:
        assert json.load(f)["critic_sees_clock"] is True
    cfg, resume, _, _ = harlac.parse_train_args(["--resume", str(tmp_path), "--total-steps", "192"])
    assert resume and cfg.critic_sees_clock
    trainer = train.Trainer(cfg)
    batch, _, _ = trainer.rollout(trainer.env.reset())
    trainer.env.close()
    for k in ("A", "B"):
        clock = batch["critic_obs"][k][:, :, -2:]  # (T, N, 2)
        np.testing.assert_array_equal(clock[0], 0.0)
        expected = np.where(batch["done"][:-1] > 0, 0.0, clock[:-1, :, 0] + 1 / 250)
        np.testing.assert_allclose(clock[1:, :, 0], expected, atol=1e-12)
        assert ((clock[:, :, 1] >= 0) & (clock[:, :, 1] <= 1)).all()
    train.train(cfg, resume=True, progress=False)
    for name, dim in (("A", 62), ("B", 21)):  # the run folder loads as the widened critics
        critic = runs.load_team(str(tmp_path), name)[0].critic
        assert (critic.net[0].in_features, critic.obs_norm.mean.numel()) == (dim, dim), name
    policy = runs.load_policy(str(tmp_path))
    r = evaluation.evaluate_sea_state(policy, 4, episodes=4, num_envs=4, seed=0)
    assert r["episodes"] == 4
    state = torch.load(tmp_path / "checkpoint.pt", weights_only=True)
    assert state["teams"]["A"]["critic"]["net.0.weight"].shape[1] == 62


def test_the_paper_critics_by_flag_and_for_runs_older_than_the_clock(tmp_path):
    """--no-critic-sees-clock trains the paper's 60-D / 19-D critics; a config.json written
    before the switch existed (no key) means those critics, for --resume and eval alike."""

    run(tmp_path, "--total-steps", "64", "--no-critic-sees-clock", "--wind-happo", "members=1")  # the paper's
    path = tmp_path / "config.json"
    with open(path) as f:
        saved = json.load(f)
    assert saved["critic_sees_clock"] is False and config.TrainConfig().critic_sees_clock is True
    del saved["critic_sees_clock"]  # as the runs before it have it
    with open(path, "w") as f:
        json.dump(saved, f)
    cfg, resume, _, _ = harlac.parse_train_args(["--resume", str(tmp_path), "--total-steps", "128"])
    assert resume and cfg.critic_sees_clock is False
    train.train(cfg, resume=True, progress=False)
    state = torch.load(tmp_path / "checkpoint.pt", weights_only=True)
    assert state["teams"]["A"]["critic"]["net.0.weight"].shape[1] == 60
    assert state["teams"]["B"]["critic"]["net.0.weight"].shape[1] == 19
    runs.load_policy(str(tmp_path))  # builds the 60-D critic it loads


@pytest.mark.parametrize("clock, terminal", [(True, True), (False, True), (True, False)])
def test_a_time_out_bootstraps_only_where_the_critic_does_not_see_time(tmp_path, clock, terminal):
    """DESIGN 4: a critic without the clock bootstraps a time-out from V(final obs); a critic
    that reads the clock learns the time-limited task, where the last step is terminal (0),
    unless the run bootstraps its time-outs (terminal_time_outs off)."""
    cfg = config.TrainConfig(num_envs=2, rollout_steps=2, total_steps=4, out=str(tmp_path), critic_sees_clock=clock,
                             wind_decision_steps=1, wind_happo={"members": 1},  # one wind agent: 19-D inputs
                             terminal_time_outs=terminal)
    trainer = train.Trainer(cfg)
    trainer.env.close()
    dims = config.critic_dims(clock)
    rng = np.random.default_rng(0)
    obs = {a: rng.normal(size=(2, 2, d[0])) for a, d in config.team_a_agents().items()}
    obs["wind"] = rng.normal(size=(2, 2, ce.WIND_OBS_DIM))
    batch = {"obs": obs, "act": {a: rng.normal(size=(2, 2, d)) for a, d in ce.ACT_DIMS.items()},
             "critic_obs": {k: rng.normal(size=(2, 2, d)) for k, d in dims.items()},
             "last_critic_obs": {k: rng.normal(size=(2, d)) for k, d in dims.items()},
             "final_critic_obs": {k: rng.normal(size=(1, d)) for k, d in dims.items()},
             "done": np.array([[0.0, 1.0], [1.0, 0.0]], dtype=np.float32),
             "truncated": np.array([[False, True], [False, False]]),  # env 1 times out at step 0
             "logp": {}, "value": {}, "next_value": {}}
    trainer.evaluate(batch)
    for k, team in trainer.teams.items():
        final = team.critic.value(torch.as_tensor(batch["final_critic_obs"][k], dtype=torch.float32)).numpy()[0]
        assert final != 0.0
        assert batch["next_value"][k][0, 1] == (0.0 if clock and terminal else final)
        assert batch["next_value"][k][1, 0] == 0.0  # env 0 terminated at step 1: never bootstrapped
        assert batch["next_value"][k][0, 0] == batch["value"][k][1, 0]  # inside an episode: V(s_{t+1})


def test_the_update_runs_on_its_own_threads_and_the_rollout_on_one(tmp_path, monkeypatch):
    """--update-threads sets torch's threads for the HAPPO update alone; the rollout and
    everything after the update are back on --torch-threads."""
    seen, real = [], trainer_module.happo_update

    def recording(team, batch, gen, trainable=None):
        seen.append(torch.get_num_threads())
        return real(team, batch, gen, trainable)

    monkeypatch.setattr(trainer_module, "happo_update", recording)
    before = torch.get_num_threads()
    trainer = run(tmp_path, "--total-steps", "128", "--update-threads", "2")
    assert seen and set(seen) == {2}
    assert torch.get_num_threads() == trainer.cfg.torch_threads == 1
    assert json.loads((tmp_path / "config.json").read_text())["update_threads"] == 2
    torch.set_num_threads(before)


@pytest.mark.parametrize("scale", [1.0, 2.0])
def test_sigma_rises_to_the_cap_its_scale_sets_when_the_adversary_always_loses(tmp_path, scale):
    """Sec. 3.5: with every episode a success the rule raises sigma each batch, up to Table 1's
    sigma times ``sigma_cap_scale``, never past it."""
    cfg = config.TrainConfig(num_envs=2, rollout_steps=25, total_steps=50, out=str(tmp_path), sigma_cap_scale=scale)
    trainer = train.Trainer(cfg)
    trainer.env.close()
    trainer.curriculum.stage = trainer.stage = 3
    trainer.curriculum.r_bar = 0.6  # a curriculum that reached stage 3 (no retreat)
    trainer.sigma, seen = 7.0, []
    for _ in range(60):
        trainer.advance_curriculum([(1, 0, 0, 0)] * 512)
        seen.append(trainer.sigma)
    assert trainer.stage == 3 and max(seen) == pytest.approx(7.0 * scale)
    assert all(s <= 7.0 * scale + 1e-12 for s in seen) and (scale == 1.0 or seen[0] > 7.0)


def test_a_new_run_takes_two_update_threads_where_it_may_use_two_cpus(tmp_path, monkeypatch):
    """Without --update-threads a new run's update gets 2 torch threads on a machine where the
    process may use 2 CPUs or more, 1 on one; the flag and a resumed run's config.json win."""
    assert [config.default_update_threads(c) for c in (1, 2, 8)] == [1, 2, 2]
    for cpus in ({0}, {0, 1}):
        monkeypatch.setattr(os, "sched_getaffinity", lambda pid, cpus=cpus: cpus)
        cfg, _, _, _ = harlac.parse_train_args(TINY + ["--out", str(tmp_path / "new")])
        assert cfg.update_threads == len(cpus)
    cfg, _, _, _ = harlac.parse_train_args(TINY + ["--update-threads", "1", "--out", str(tmp_path / "new")])
    assert cfg.update_threads == 1
    run(tmp_path / "one", "--total-steps", "64", "--update-threads", "1")
    cfg, resume, _, _ = harlac.parse_train_args(["--resume", str(tmp_path / "one"), "--total-steps", "128"])
    assert resume and cfg.update_threads == 1  # the run's own setting, on the 2 CPUs above


@pytest.mark.parametrize("entry", ["harlac", "experiments.same_rows.__main__"])
def test_openmp_threads_wait_passively_once_torch_loads(entry):
    """The command line and the experiments set OMP_WAIT_POLICY=PASSIVE before torch is first
    imported (OpenMP reads it then), whether they import torch themselves or a command does later
    (the command line imports it inside the subcommands)."""
    probe = ("import os, sys\n"
             "seen = []\n"
             "class Watch:\n"
             "    def find_spec(self, name, path=None, target=None):\n"
             "        if name == 'torch' and not seen:\n"
             "            seen.append(os.environ.get('OMP_WAIT_POLICY'))\n"
             "sys.meta_path.insert(0, Watch())\n"
             f"import {entry}\n"
             "import torch\n"
             "print(seen[0])\n")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    done = subprocess.run([sys.executable, "-c", probe], cwd=root, env=env, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr[-500:]
    assert done.stdout.strip().splitlines()[-1] == "PASSIVE"


def test_openmp_keeps_a_wait_policy_already_set(monkeypatch):
    monkeypatch.setenv("OMP_WAIT_POLICY", "ACTIVE")
    importlib.reload(openmp)
    assert os.environ["OMP_WAIT_POLICY"] == "ACTIVE"
    monkeypatch.delenv("OMP_WAIT_POLICY")
    importlib.reload(openmp)
    assert os.environ["OMP_WAIT_POLICY"] == "PASSIVE"


@pytest.mark.parametrize("method, rule, moves", [("harl-ac", "", True), ("dr", "", False), ("harl-ac", "fixed", False),
                                                 ("dr", "bidirectional", True)])
def test_the_sigma_rule_moves_stage_3s_sigma_only_where_it_is_bidirectional(tmp_path, method, rule, moves):
    """Sec. 3.5 against Sec. 4.1: with every episode a failure the bidirectional rule lowers sigma
    each batch down to sigma_min = 3.5; the fixed rule holds Table 1's 7. The method's own rule
    by default (harl-ac bidirectional, dr fixed); the ablation's cells swap them."""
    cfg = config.TrainConfig(method=method, sigma_rule=rule, num_envs=2, rollout_steps=25, total_steps=50,
                             out=str(tmp_path))
    assert cfg.sigma_rule == (rule or ("bidirectional" if method == "harl-ac" else "fixed"))
    trainer = train.Trainer(cfg)
    trainer.env.close()
    trainer.curriculum.stage = trainer.stage = 3
    trainer.curriculum.r_bar = trainer.curriculum.advance  # a curriculum that reached stage 3
    trainer.curriculum.retreat = 0.0  # failing batches must not retreat, for the test
    trainer.sigma, seen = 7.0, []
    for _ in range(30):
        trainer.advance_curriculum([(0, 1, 0, 1)] * 512)
        seen.append(trainer.env.sigma)
    assert trainer.stage == 3
    assert (min(seen), seen[0]) == ((pytest.approx(3.5), pytest.approx(6.65)) if moves else (7.0, 7.0))


def test_a_sigma_rule_that_cannot_apply_is_a_one_line_error():
    with pytest.raises(ValueError, match="--sigma-rule bidirectional needs a curriculum"):
        config.TrainConfig(method="baseline-ss4", sigma_rule="bidirectional")
    with pytest.raises(ValueError, match="--sigma-rule must be one of bidirectional, fixed"):
        config.TrainConfig(sigma_rule="up")


def test_a_config_json_without_the_sigma_rule_reads_as_its_methods_own():
    for run, rule in (("results/harl-ac-seed0", "bidirectional"), ("results/dr-seed0", "fixed")):
        saved = runs.read_config_dict(run)
        assert "sigma_rule" not in saved
        cfg = config.train_config_from_json(saved)
        assert cfg.sigma_rule == rule and cfg.variant == cfg.method


def test_the_retreat_rule_reaches_the_stage_curriculum(tmp_path):
    """Sec. 3.4's retreat, literal by default, or the options ``--retreat-rule falling`` and ``restart``: a batch
    at 100 % that meets r_bar 0.285 in stage 2 (as after a retreat's warm-up) demotes the team only under the
    literal rule; under "restart", with the restart pending that a retreat leaves, it sets r_bar := 1 and
    advances the team to stage 3."""
    for rule, pending, stage in (("literal", False, 1), ("falling", False, 2), ("restart", False, 2),
                                 ("restart", True, 3)):
        flags = [] if rule == "literal" else ["--retreat-rule", rule]  # literal: the default
        cfg = harlac.parse_train_args(TINY + ["--out", str(tmp_path / f"{rule}-{pending}"), *flags])[0]
        trainer = train.Trainer(cfg)
        try:
            assert cfg.retreat_rule == trainer.curriculum.retreat_rule == rule
            trainer.curriculum.stage = trainer.stage = 2
            trainer.curriculum.r_bar, trainer.curriculum.restart_pending = 0.285, pending
            trainer.advance_curriculum([(1, 0, 0, 0)] * 512)
            assert trainer.stage == trainer.curriculum.stage == stage
        finally:
            trainer.env.close()


@pytest.mark.parametrize("settings, message", [
    ({"method": "baseline-ss4", "retreat_rule": "falling"}, "--retreat-rule falling needs a curriculum"),
    ({"method": "baseline-ss4", "retreat_rule": "restart"}, "--retreat-rule restart needs a curriculum"),
    ({"retreat_rule": "never"}, "--retreat-rule must be one of literal, falling, restart")])
def test_a_retreat_rule_that_cannot_apply_is_a_one_line_error(settings, message):
    with pytest.raises(ValueError, match=message):
        config.TrainConfig(**settings)


def test_a_run_saved_without_the_retreat_rule_reads_and_resumes_as_literal():
    """The committed runs' config.json and checkpoint.pt predate the key: the literal rule they trained with."""
    for run in ("results/harl-ac-seed0", "results/dr-seed0"):
        saved = runs.read_config_dict(run)
        assert "retreat_rule" not in saved and config.train_config_from_json(saved).retreat_rule == "literal"
        state = runs.load_checkpoint(os.path.join(run, "checkpoint.pt"))["curriculum"]
        assert "retreat_rule" not in state["config"]
        literal = StageCurriculum()
        literal.load_state_dict(state)
        assert literal.transitions == state["transitions"] and literal.history == state["history"]
        assert "restart_pending" not in state and not literal.restart_pending
        with pytest.raises(ValueError, match="differs from this run"):
            StageCurriculum(retreat_rule="falling").load_state_dict(state)


def test_each_teams_advantages_use_its_own_discount(tmp_path, monkeypatch):
    """``--wind-happo gamma=... lam=...`` reaches Team B's GAE; Team A keeps Appendix B's 0.99 / 0.95."""
    seen = {}
    real_gae = trainer_module.gae

    def spy(reward, value, next_value, done, gamma, lam, learn=None):
        seen[learn is not None] = (gamma, lam)  # Team B learns at its decisions (a mask), Team A every step
        return real_gae(reward, value, next_value, done, gamma, lam, learn)

    monkeypatch.setattr(trainer_module, "gae", spy)
    cfg = config.TrainConfig(num_envs=4, rollout_steps=16, total_steps=64, out=str(tmp_path), wind_decision_steps=4,
                             wind_happo={"members": 3, "crowding_coef": 1.0, "gamma": 0.9, "lam": 0.8})
    trainer = train.Trainer(cfg)
    try:
        trainer.stage = 2
        batch, _, _ = trainer.rollout(trainer.env.set_stage(2))
        trainer.update(batch)
    finally:
        trainer.env.close()
    assert seen == {False: (0.99, 0.95), True: (0.9, 0.8)}


@pytest.mark.parametrize("stage", [1, 3])
def test_the_held_wind_is_computed_only_where_it_decides(tmp_path, stage, monkeypatch):
    """The wind's actor runs on the envs whose wind decides at a step, and on none in a stage
    without wind (``Trainer.wind_acts``); its log-probs, means and its critic's values are taken
    at those samples alone (NaN elsewhere), and the held action is what the env gets between."""
    cfg = config.TrainConfig(num_envs=6, rollout_steps=12, total_steps=72, out=str(tmp_path), wind_decision_steps=4)
    trainer = train.Trainer(cfg)
    trainer.stage = stage
    obs = trainer.env.set_stage(stage, 7.0 if stage == 3 else 0.0)
    wind, seen, real = trainer.teams["B"].actors["wind"], [], trainer.teams["B"].actors["wind"].sample_rows
    monkeypatch.setattr(wind, "sample_rows", lambda o, rows, d=False: seen.append(rows.copy()) or real(o, rows, d))
    try:
        batch, _, _ = trainer.rollout(obs)
    finally:
        trainer.env.close()
    acts = batch["acts"]  # (T, N)
    assert [list(r) for r in seen] == [list(np.flatnonzero(a)) for a in acts]
    if stage == 1:
        assert not acts.any() and np.isnan(batch["logp"]["wind"]).all() and "wind_mean" not in batch
        return
    assert (acts == batch["decides"]).all() and acts[0].all() and 0 < acts.mean() < 1
    for got in (batch["logp"]["wind"], batch["value"]["B"], batch["wind_mean"][..., 0]):
        assert np.isfinite(got[acts]).all() and np.isnan(got[~acts]).all()
    held = batch["act"]["wind"]  # between decisions: the action of the env's last decision, as the env clipped it
    for t, n in zip(*np.nonzero(~acts)):
        assert np.array_equal(held[t, n], np.clip(held[t - 1, n], -1.0, 1.0))
    assert np.isfinite(batch["next_value"]["B"][batch["learn"]["B"]]).all()


def test_the_authority_rule_moves_the_winds_model_and_each_stage_starts_at_the_default(tmp_path):
    """--authority-rule bidirectional (the kit's option): with every episode a success the rule
    raises the wind's authority level 0.05 a batch up to 1, the wind model following
    ``config.wind_constants`` (the run's tau_mean and a_max at 1); a stage change starts the next
    stage at level 0; a checkpoint keeps the level, and progress.csv logs it."""
    cfg = config.TrainConfig(num_envs=2, rollout_steps=25, total_steps=50, out=str(tmp_path), sigma_rule="fixed",
                             authority_rule="bidirectional", wind_tau_mean_s=0.5, wind_a_max_mps2=16.0)
    trainer = train.Trainer(cfg)
    assert trainer.authority == 0.0 and trainer.env.wind.constants.tau_mean_s == 4.0
    trainer.curriculum.stage = trainer.stage = 3
    trainer.curriculum.r_bar = 0.6  # a curriculum that reached stage 3 (no retreat)
    trainer.sigma, seen = 7.0, []
    for _ in range(25):
        trainer.advance_curriculum([(1, 0, 0, 0)] * 512)
        seen.append((trainer.authority, trainer.env.wind.constants.tau_mean_s, trainer.env.wind.constants.a_max_mps2))
    assert [round(g, 10) for g, _, _ in seen[:3]] == [0.05, 0.1, 0.15] and seen[-1] == (1.0, 0.5, 16.0)
    assert all(t1 <= t0 and a1 >= a0 for (_, t0, a0), (_, t1, a1) in zip(seen, seen[1:]))
    assert trainer.sigma == 7.0  # sigma holds Table 1's
    state = trainer.state_dict()
    again = train.Trainer(cfg)
    again.env.close()
    again.load_state_dict(state)
    assert again.authority == 1.0 and again.env.wind.constants.a_max_mps2 == 16.0
    trainer.curriculum.r_bar = 0.0  # the next batch retreats to stage 2
    trainer.advance_curriculum([(0, 1, 0, 1)] * 512)
    trainer.env.close()
    assert trainer.stage == 2 and trainer.authority == 0.0 and trainer.env.wind.constants.tau_mean_s == 4.0
    assert progress.progress_keys(cfg)[-3:] == progress.AUTHORITY_KEYS
    assert progress.progress_keys(config.TrainConfig()) == progress.PROGRESS_KEYS


def test_the_authority_rule_needs_the_learned_wind_and_a_fixed_sigma():
    for bad in ({"sigma_rule": "bidirectional"}, {"method": "dr", "sigma_rule": "fixed"}):
        with pytest.raises(ValueError, match="--authority-rule bidirectional"):
            config.TrainConfig(authority_rule="bidirectional", **bad)
    with pytest.raises(ValueError, match="--authority-rule must be one of"):
        config.TrainConfig(authority_rule="sometimes")
    saved = json.loads(runs.config_to_json(config.TrainConfig()))
    del saved["authority_rule"]
    assert config.train_config_from_json(saved).authority_rule == "fixed"  # a config.json without the key
