"""The catch task behind PettingZoo's Parallel API (``pettingzoo_env.py``), in real PyBullet."""

import contextlib
import functools
import io
import math
import os
import re

import numpy as np
import pytest
import torch
from pettingzoo.test import parallel_api_test, parallel_seed_test

import catch_env as ce
import pettingzoo_env as pz
import runs
from scripted import scripted_policy

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RUN = os.path.join(ROOT, "results", "harl-ac-seed0")
SEA_STATE_4 = {"method": "dr", "stage": 3, "sigma": 4.0}  # evaluation.py's conditions at sea state 4


@pytest.fixture
def make():
    made = []

    def make(**kwargs):
        made.append(pz.parallel_env(**kwargs))
        return made[-1]

    yield make
    for env in made:
        env.close()


def noisy_scripted(obs, rng):
    """The scripted controller with Gaussian noise: episodes that succeed, crash and time out."""
    return {k: v + rng.normal(0.0, 0.3, v.shape) for k, v in scripted_policy(obs).items()}


def play_episode(env, seed, rng):
    """Reset ``env`` with ``seed`` and play one episode of noisy scripted actions; returns
    the observations, rewards and the outcome."""
    obs, _ = env.reset(seed=seed)
    trace, rewards = [obs], []
    while env.agents:
        actions = noisy_scripted({a: o[None].astype(float) for a, o in obs.items()}, rng)
        obs, rew, _, _, infos = env.step({a: actions[a][0] for a in env.agents})
        trace.append(obs)
        rewards.append(rew)
    return trace, rewards, pz.outcome(infos["drone"])


# ---------------------------------------------------------------- PettingZoo's own tests
@pytest.mark.parametrize("method", ["harl-ac", "dr"])
def test_pettingzoos_api_and_seed_tests_pass(method):
    env = pz.parallel_env(method=method)
    try:
        parallel_api_test(env, num_cycles=1000)
    finally:
        env.close()
    parallel_seed_test(functools.partial(pz.parallel_env, method=method))


@pytest.mark.filterwarnings("ignore:Live agent was not given")
def test_a_wind_that_acts_at_its_decisions_passes_the_seed_test_and_not_the_api_test(make):
    """The API test takes an agent that leaves ``agents`` for a dead one (the module docstring)."""
    parallel_seed_test(functools.partial(pz.parallel_env, wind_acts="decisions"))
    with pytest.raises(AssertionError, match="wind"):
        parallel_api_test(make(wind_acts="decisions"), num_cycles=30)


def test_agents_spaces_and_state_are_the_papers_with_named_slices(make):
    env = make()
    assert env.possible_agents == ["drone", "arm", "wind"]
    assert make(method="dr").possible_agents == make(method="baseline-ss4").possible_agents == ["drone", "arm"]
    for agent, obs_dim, act_dim in (("drone", 23, 4), ("arm", 37, 6), ("wind", 19, 3)):
        assert env.observation_space(agent).shape == (obs_dim,)
        box = env.action_space(agent)
        assert box.shape == (act_dim,) and (box.low == -1).all() and (box.high == 1).all()
        assert max(s.stop for s in pz.OBS_SLICES[agent].values()) == obs_dim
    obs, infos = env.reset(seed=1)
    assert set(obs) == set(infos) == set(env.agents) == set(env.possible_agents)
    assert all(env.observation_space(a).contains(o) for a, o in obs.items())
    # the named slices mean the same state in every agent's observation (DESIGN 3)
    drone, arm, wind = obs["drone"], obs["arm"], obs["wind"]
    assert np.array_equal(arm[pz.OBS_SLICES["arm"]["drone_pos"]], drone[pz.OBS_SLICES["drone"]["pos"]])
    assert np.array_equal(wind[pz.OBS_SLICES["wind"]["ee_pos"]], drone[pz.OBS_SLICES["drone"]["ee_pos"]])
    assert pz.ACT_SLICES["drone"] == {"thrust": slice(0, 1), "body_rates": slice(1, 4)}
    start = [0.0, 0.0]  # the episode clock: no step taken, no hold
    state = env.state()
    assert env.state_space.shape == state.shape == (62,) and np.array_equal(state, np.concatenate([drone, arm, start]))
    assert np.array_equal(env.team_state("A"), state) and np.array_equal(infos["arm"]["team_state"], state)
    assert env.team_state_spaces["B"].shape == (21,) and np.array_equal(env.team_state("B"), np.append(wind, start))
    assert np.array_equal(infos["wind"]["team_state"], env.team_state("B"))
    assert list(make(method="dr").team_state_spaces) == ["A"]


def test_infos_are_numbers_with_the_same_keys_at_reset_and_every_step(make):
    env = make()
    _, first = env.reset(seed=4)
    keys = {a: set(v) for a, v in first.items()}
    assert keys["drone"] == {*pz.OUTCOMES, "crash_cause", "wind_decides", "team_state"} == keys["wind"]
    assert not any(first["drone"][k] for k in (*pz.OUTCOMES, "crash_cause")) and first["drone"]["wind_decides"]
    seen = [first]
    while env.agents:
        seen.append(env.step({a: env.action_space(a).high for a in env.agents})[4])  # full thrust, spin: a crash
    for infos in seen:
        for agent, info in infos.items():
            assert set(info) == keys[agent]
            assert all(isinstance(info[k], bool) for k in (*pz.OUTCOMES, "wind_decides"))
            assert type(info["crash_cause"]) is int and info["team_state"].dtype == np.float32
    last = seen[-1]["wind"]
    assert pz.outcome(last) == "crash" and pz.CRASH_CAUSES[last["crash_cause"]] != "none"
    assert pz.outcome(seen[-2]["wind"]) is None and seen[-2]["wind"]["crash_cause"] == 0
    assert set(make(method="dr").reset(seed=0)[1]["drone"]) == {*pz.OUTCOMES, "crash_cause", "team_state"}


# ---------------------------------------------------------------- one copy of the rules
@pytest.mark.parametrize("method, kwargs, seed", [("harl-ac", {}, 5), ("harl-ac", {"wind_acts": "decisions"}, 5),
                                                  ("dr", {"sigma": 4.0}, 6)])
def test_the_same_actions_give_catch_envs_observations_rewards_and_outcomes(make, method, kwargs, seed):
    """CatchEnv(num_envs=1) and the ParallelEnv, the same seed and actions over episodes that
    succeed, crash and time out (the ParallelEnv reset without a seed after each, CatchEnv
    resetting itself). A wind that acts at its decisions is asked at CatchEnv's decision
    steps alone, and gets r_B summed over the steps since it last acted."""
    ref = ce.CatchEnv(1, stage=3, method=method, seed=seed, wind_decision_steps=25,
                      sigma=kwargs.get("sigma"))
    env = make(method=method, stage=3, **kwargs)
    rng = np.random.default_rng(seed)
    try:
        ref.rng = np.random.default_rng(seed)  # as reset(seed=seed) does: the next episode is the seed's first
        ref_obs = ref.reset()
        obs, _ = env.reset(seed=seed)
        outcomes, held = [], 0.0
        for _ in range(800):
            assert all(np.array_equal(obs[a], ref_obs[a][0].astype(np.float32)) for a in obs)
            deciding = method == "harl-ac" and ref.wind.decides()[0]
            assert set(env.agents) == set(env.possible_agents) - ({"wind"} if "wind_acts" in kwargs and not deciding
                                                                   else set())
            actions = noisy_scripted(ref_obs, rng)
            ref_obs, ref_rew, ref_term, ref_trunc, info = ref.step(actions)
            obs, rew, term, trunc, infos = env.step({a: actions[a][0] for a in env.agents})
            held += ref_rew["B"][0]
            ended = ref_obs if not (ref_term[0] or ref_trunc[0]) else info["final_obs"]
            assert all(np.array_equal(obs[a], ended[a][0].astype(np.float32)) for a in obs)
            assert set(term) == set(trunc) == set(env.possible_agents)
            for a in obs:
                assert rew[a] == (ref_rew["A"][0] if pz.TEAM[a] == "A" else pytest.approx(held, abs=1e-9))
                assert math.isclose(sum(env.reward_terms(a).values()), rew[a], abs_tol=1e-9)
                assert infos[a]["crash_cause"] == info["crash_cause"][0]
                assert all(infos[a][k] == info[k][0] for k in pz.OUTCOMES)
            assert all((term[a], trunc[a]) == (ref_term[0], ref_trunc[0]) for a in term)
            if "wind" in obs:
                held = 0.0
            outcome = pz.outcome(infos["drone"])
            if outcome:
                outcomes.append(outcome)
                assert env.agents == [] and set(obs) == set(env.possible_agents)
                obs, _ = env.reset()
        assert set(outcomes) == {"success", "crash", "timeout"}, outcomes
    finally:
        ref.close()


def test_a_wind_action_between_decisions_is_not_asked_for_and_changes_nothing(make):
    """Stage 3, the wind deciding every 25 steps: between decisions an env that acts at its
    decisions leaves the wind out of ``agents`` and ignores a wind action sent all the same,
    and an env that asks every step flags those steps ``wind_decides`` False and ignores its
    action there; the same wind actions at the decisions give the same episode. A different
    action at a decision changes it."""
    rng = np.random.default_rng(0)
    steps = 60
    team_a = [{"drone": rng.uniform(-0.2, 0.2, 4), "arm": rng.uniform(-1, 1, 6)} for _ in range(steps)]
    decisions = rng.uniform(-1, 1, (steps, 3))  # the wind's action at t where t is a decision

    def play(wind_acts, between, decisions=decisions):
        env = make(wind_acts=wind_acts)
        _, infos = env.reset(seed=7)
        trace, asked = [], []
        for t in range(steps):
            asked.append("wind" in env.agents)
            wind = decisions[t] if infos["drone"]["wind_decides"] else between(t)
            obs, rew, _, _, infos = env.step({**team_a[t], "wind": wind})
            trace.append((obs["drone"], rew["drone"]))
        return trace, asked

    base, asked = play("decisions", lambda t: np.zeros(3))
    assert asked == [t % 25 == 0 for t in range(steps)]
    for wind_acts, between in (("decisions", lambda t: rng.uniform(-1, 1, 3)), ("every_step", lambda t: -decisions[t])):
        trace, asked = play(wind_acts, between)
        assert all(asked) == (wind_acts == "every_step")
        assert all(np.array_equal(a[0], b[0]) and a[1] == b[1] for a, b in zip(base, trace))
    other = decisions.copy()
    other[25] = -other[25]  # the second decision
    changed, _ = play("decisions", lambda t: np.zeros(3), other)
    assert all(np.array_equal(a[0], b[0]) for a, b in zip(base[:25], changed[:25]))
    assert not np.array_equal(changed[-1][0], base[-1][0])


def test_the_team_states_are_what_the_trainer_feeds_its_critics():
    """A Trainer's rollout (one env, stage 3, Team B a single wind agent) played again through
    the ParallelEnv: before each step, ``team_state`` and the infos' ``team_state`` are the
    critic inputs the Trainer stacked for that step, over an episode's end."""
    from config import TrainConfig
    from train import Trainer

    cfg = TrainConfig(num_envs=1, rollout_steps=160, wind_happo={"members": 1}, out="unused")
    trainer = Trainer(cfg)
    trainer.stage, trainer.sigma = 3, 7.0
    trainer.env.set_stage(3, 7.0)
    trainer.env.rng = np.random.default_rng(9)
    try:
        batch, outcomes, _ = trainer.rollout(trainer.env.reset())
    finally:
        trainer.env.close()
    assert outcomes, "no episode ended in the rollout"
    env = pz.parallel_env(stage=3, sigma=7.0, wind_acts="decisions")
    try:
        _, infos = env.reset(seed=9)
        for t in range(cfg.rollout_steps):
            if not env.agents:
                _, infos = env.reset()
            for team in ("A", "B"):
                want = batch["critic_obs"][team][t, 0].astype(np.float32)
                assert np.array_equal(env.team_state(team), want), (t, team)
                assert all(np.array_equal(infos[a]["team_state"], want) for a in infos if pz.TEAM[a] == team)
            _, _, _, _, infos = env.step({a: batch["act"][a][t, 0] for a in env.agents})
    finally:
        env.close()


def test_a_seed_gives_the_same_episode_and_no_seed_continues(make):
    env = make()
    first = play_episode(env, 3, np.random.default_rng(0))
    play_episode(env, 4, np.random.default_rng(1))  # another episode between
    again = play_episode(env, 3, np.random.default_rng(0))
    assert first[2] == again[2] and first[1] == again[1]
    assert len(first[0]) == len(again[0])
    assert all(np.array_equal(a[k], b[k]) for a, b in zip(first[0], again[0]) for k in a)
    unseeded, _ = env.reset()
    assert not np.array_equal(unseeded["drone"], first[0][0]["drone"])


def test_an_ended_episode_ends_every_agent_until_reset(make):
    env = make(method="dr")
    env.reset(seed=2)
    steps = 0
    while env.agents:
        obs, _, term, trunc, infos = env.step({a: env.action_space(a).high for a in env.agents})  # full thrust, spin
        steps += 1
    assert term == {"drone": True, "arm": True} and trunc == {"drone": False, "arm": False}
    assert pz.outcome(infos["drone"]) == "crash" and steps < 250
    assert np.array_equal(env.state()[:60], np.concatenate([obs["drone"], obs["arm"]]))  # the last step's state
    assert np.allclose(env.state()[60:], [steps / 250, 0.0])
    with pytest.raises(RuntimeError, match="reset"):
        env.step({"drone": np.zeros(4), "arm": np.zeros(6)})
    obs, _ = env.reset()
    assert env.agents == ["drone", "arm"] and obs["drone"][pz.OBS_SLICES["drone"]["prev_action"]].tolist() == [0] * 4


def test_the_time_out_is_a_truncation(make):
    """A drone that hovers where it spawned, more than 1 m from the goal, in stage 1 (no wind)."""
    env = make(method="dr", stage=1)
    for seed in range(100):  # the first spawn that far from the goal
        obs, _ = env.reset(seed=seed)
        drone = obs["drone"]
        goal = drone[pz.OBS_SLICES["drone"]["ee_pos"]] + [0.0, 0.0, ce.GOAL_ABOVE_EE_M]
        if np.linalg.norm(drone[pz.OBS_SLICES["drone"]["pos"]] - goal) > 1.0:
            break
    steps = 0
    while env.agents:
        obs, _, term, trunc, infos = env.step({"drone": np.zeros(4), "arm": np.zeros(6)})  # hover, arm upright
        steps += 1
    assert steps == 250 and trunc == {"drone": True, "arm": True} and term == {"drone": False, "arm": False}
    assert pz.outcome(infos["arm"]) == "timeout"


# ---------------------------------------------------------------- bad input
def test_bad_input_is_a_one_line_error_naming_it(make):
    env = make()
    env_dr = make(method="dr")
    for before_reset in (lambda: env.step({"drone": np.zeros(4), "arm": np.zeros(6), "wind": np.zeros(3)}),
                         env.state):
        with pytest.raises(RuntimeError, match="reset"):
            before_reset()
    env.reset(seed=0)
    env_dr.reset(seed=0)
    good = {"drone": np.zeros(4), "arm": np.zeros(6), "wind": np.zeros(3)}
    cases = [
        (lambda: env.action_space("boat"), KeyError, "unknown agent 'boat'"),
        (lambda: env.observation_space("boat"), KeyError, "unknown agent 'boat'"),
        (lambda: env.step({**good, "boat": np.zeros(3)}), KeyError, "unknown agent 'boat'"),
        (lambda: env_dr.step(good), KeyError, "unknown agent 'wind'.*dr env are drone, arm"),
        (lambda: env.step({"drone": np.zeros(4), "arm": np.zeros(6)}), KeyError, "no 'wind' entry"),
        (lambda: env.step({**good, "arm": np.zeros(5)}), ValueError, r"'arm' has shape \(5,\); expected \(6,\)"),
        (lambda: env.step({**good, "drone": [0.0, np.nan, 0.0, 0.0]}), ValueError, "'drone' is not finite"),
        (lambda: env.reset(seed=-1), ValueError, "seed"),
        (lambda: pz.parallel_env(render_mode="video"), ValueError, "render_mode"),
        (lambda: pz.parallel_env(wind_acts="sometimes"), ValueError, "wind_acts"),
        (lambda: env_dr.team_state("B"), KeyError, "unknown team 'B'.*dr env are A"),
        (lambda: env.reward_terms("boat"), KeyError, "unknown agent 'boat'"),
        (lambda: pz.parallel_env(sigma=-1.0), ValueError, "sigma"),
        (lambda: pz.parallel_env(sigma="4"), ValueError, "sigma"),
        (lambda: pz.parallel_env(method="baseline-ss4", stage=1), ValueError, "method='dr'"),
        (lambda: pz.parallel_env(stage=4), ValueError, "stage"),
        (lambda: pz.parallel_env(method="mappo"), ValueError, "method"),
    ]
    for call, error, message in cases:
        with pytest.raises(error, match=message) as caught:
            call()
        assert "\n" not in str(caught.value)
    assert env.agents == env.possible_agents  # nothing was stepped


def test_an_action_outside_the_box_is_clipped_to_it(make):
    inside = {"drone": np.array([0.5, 1.0, -1.0, 0.2]), "arm": np.array([1.0, -1.0, 0.0, 0.3, 1.0, -1.0])}
    outside = {a: np.where(np.abs(v) == 1.0, 3.0 * v, v) for a, v in inside.items()}  # a Gaussian's tail
    outs = []
    for actions in (inside, outside):
        env = make(method="dr")
        env.reset(seed=5)
        outs.append([env.step(actions)[0] for _ in range(5)])
    assert all(np.array_equal(a[k], b[k]) for a, b in zip(*outs) for k in a)


def test_rgb_array_renders_the_scene(make):
    env = make(render_mode="rgb_array")
    with pytest.raises(RuntimeError, match="reset"):
        env.render()
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (300, 400, 3) and frame.dtype == np.uint8 and frame.std() > 10
    with pytest.warns(UserWarning, match="render_mode"):
        assert make().render() is None  # no render mode: a warning, no frame


# ---------------------------------------------------------------- the docs and a trained Team A
@pytest.mark.parametrize("doc, heading", [("README.md", "## The catch task as a PettingZoo ParallelEnv"),
                                          ("docs/ecosystem.md", "## A trained Team A through the env")])
def test_the_docs_examples_run_as_printed(doc, heading):
    text = open(os.path.join(ROOT, doc), encoding="utf-8").read()
    section = text.split(heading, 1)[1].split("\n## ", 1)[0]
    code = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert len(code) == 1
    out = io.StringIO()
    cwd = os.getcwd()
    os.chdir(ROOT)  # the docs' commands run from the repository root
    try:
        with contextlib.redirect_stdout(out):
            exec(compile(code[0], doc, "exec"), {})
    finally:
        os.chdir(cwd)
    expected = re.findall(r"^print\(.*\)  # (.*)$", code[0], flags=re.M)  # what each print's comment says
    assert len(expected) == 1 and out.getvalue().splitlines() == expected


@pytest.mark.slow
def test_a_trained_team_a_succeeds_through_it_as_eval_reports_at_sea_state_4(make):
    """256 episodes of results/harl-ac-seed0's Team A (mean actions) through the ParallelEnv
    against its eval.csv at sea state 4 (1,024 episodes of CatchEnv(64)): the failures are
    no more than a binomial at eval's failure rate gives with probability 0.001 (about 45 s on a
    free core)."""
    torch.set_num_threads(1)
    policy = runs.load_policy(RUN)
    env = make(**SEA_STATE_4)
    outcomes = []
    obs, _ = env.reset(seed=0)
    for episode in range(256):
        if episode:
            obs, _ = env.reset()
        while env.agents:
            actions = policy({a: o[None] for a, o in obs.items()})
            obs, _, _, _, infos = env.step({a: actions[a][0] for a in env.agents})
        outcomes.append(pz.outcome(infos["drone"]))
    failures = sum(o != "success" for o in outcomes)
    row = next(r for r in runs.read_csv(os.path.join(RUN, "eval.csv")) if r["sea_state"] == "4")
    q = max(1.0 - float(row["success"]), 1.0 / int(row["episodes"]))  # eval's failure rate (at least 1 episode's)
    tail = 1.0 - sum(math.comb(256, k) * q**k * (1 - q) ** (256 - k) for k in range(failures))  # P(X >= failures)
    assert tail > 1e-3, f"{failures} of 256 episodes failed; eval.csv: success {row['success']}"
