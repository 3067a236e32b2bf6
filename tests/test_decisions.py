"""Tests of the wind agent's decision steps: the held action in the wind model, the
per-decision rewards and values (decisions.py), GAE over decisions, and the Trainer's Team B
batch when the wind holds its actions."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import config
import train
import trainer as trainer_module  # the module (tests name their Trainer `trainer`)
from decisions import held_action_steps
from happo import gae
from wind import WIND, AdversarialWind


@st.composite
def rollouts(draw):
    """A (T, N) rollout whose decisions follow an episode clock of period k, as the wind
    model's are: a decision at each episode's first step and every k steps after."""
    T, N, k = draw(st.integers(1, 12)), draw(st.integers(1, 3)), draw(st.integers(1, 5))
    rng = np.random.default_rng(draw(st.integers(0, 2**16)))
    dones = (rng.random((T, N)) < draw(st.sampled_from([0.0, 0.1, 0.3]))).astype(np.float32)
    since = rng.integers(0, 3 * k, size=N)  # steps into the episode at the rollout's start
    decides = np.zeros((T, N), dtype=bool)
    for t in range(T):
        decides[t] = since % k == 0
        since = np.where(dones[t] > 0, 0, since + 1)
    last_decides = since % k == 0
    f = lambda *s: rng.normal(size=s).astype(np.float32)  # noqa: E731
    boot = np.where(dones > 0, f(T, N), 0.0).astype(np.float32)
    return f(T, N), dones, boot, f(T, N), f(N), decides, last_decides


def reference(rewards, dones, boot, values, last_values, decides, last_decides):
    """Each decision on its own: walk its held steps forward to the next decision, the
    episode's end or the rollout's end."""
    T, N = rewards.shape
    dec = np.concatenate([decides, np.asarray(last_decides)[None]], axis=0)
    vals = np.concatenate([values, last_values[None]], axis=0)
    out = {}
    for n in range(N):
        for t in np.flatnonzero(decides[:, n]):
            total, e = 0.0, t
            while True:
                total += float(rewards[e, n])
                if dones[e, n] > 0 or dec[e + 1, n] or e + 1 == T:
                    break
                e += 1
            complete = dones[e, n] > 0 or bool(dec[e + 1, n])
            nv = boot[e, n] if dones[e, n] > 0 else vals[e + 1, n]
            out[t, n] = (total, float(dones[e, n]), float(nv), complete)
    return out


@given(rollouts())
@settings(max_examples=200, deadline=None)
def test_each_decision_sums_its_held_rewards_and_bootstraps_from_the_next_decision(r):
    R, D, NV, learn = held_action_steps(*r)
    ref = reference(*r)
    assert learn.sum() == sum(c for *_, c in ref.values())
    for (t, n), (total, done, nv, complete) in ref.items():
        assert learn[t, n] == complete
        if complete:
            assert R[t, n] == pytest.approx(total, rel=1e-5, abs=1e-5)
            assert D[t, n] == done and NV[t, n] == pytest.approx(nv)
    assert not (learn & ~r[5]).any()  # only decisions are samples


@given(rollouts())
@settings(max_examples=100, deadline=None)
def test_with_a_decision_every_step_the_rollout_comes_back_unchanged(r):
    rewards, dones, boot, values, last, _, _ = r
    every = np.ones_like(dones, dtype=bool)
    R, D, NV, learn = held_action_steps(rewards, dones, boot, values, last, every, np.ones(len(last), bool))
    following = np.concatenate([values[1:], last[None]], axis=0)
    assert np.array_equal(R, rewards) and np.array_equal(D, dones) and learn.all()
    assert np.array_equal(NV, np.where(dones > 0, boot, following))
    a1, r1 = gae(R, values, NV, D, 0.99, 0.95)
    a2, r2 = gae(R, values, NV, D, 0.99, 0.95, learn)
    assert np.array_equal(a1, a2) and np.array_equal(r1, r2)


@given(rollouts())
@settings(max_examples=100, deadline=None)
def test_gae_over_decisions_is_gae_of_each_envs_sequence_of_decisions(r):
    rewards, dones, boot, values, last, decides, last_decides = r
    R, D, NV, learn = held_action_steps(*r)
    adv, _ = gae(R, values, NV, D, 0.9, 0.8, learn)
    for n in range(rewards.shape[1]):
        steps = np.flatnonzero(learn[:, n])
        expect, following = {}, 0.0
        for t in steps[::-1]:  # a plain GAE over this env's decisions, last first
            following = R[t, n] + 0.9 * NV[t, n] - values[t, n] + 0.9 * 0.8 * (1 - D[t, n]) * following
            expect[t] = following
        for t in steps:
            assert adv[t, n] == pytest.approx(expect[t], rel=1e-5, abs=1e-5)


def test_the_wind_model_holds_an_action_between_decisions_and_decides_at_an_episodes_start():
    rng_a, rng_b = np.random.default_rng(0), np.random.default_rng(0)
    held, every = AdversarialWind(2, WIND, decision_steps=3), AdversarialWind(2, WIND)
    actions = np.random.default_rng(1).uniform(-1, 1, size=(7, 2, 3))
    applied = []
    for t in range(7):
        if t == 4:
            held.reset([1])  # env 1 starts a new episode: it decides at once
            every.reset([1])
        assert held.decides().tolist() == [t % 3 == 0, t in (0, 3) or t >= 4 and (t - 4) % 3 == 0]
        v = held.step(actions[t], 2.0, 3, rng_a)
        applied.append(held.held.copy())
        assert np.array_equal(v, every.step(applied[-1], 2.0, 3, rng_b))  # the wind of the held action
    assert np.array_equal(applied[2][0], actions[0][0]) and np.array_equal(applied[3][0], actions[3][0])
    assert np.array_equal(applied[5][1], actions[4][1]) and np.array_equal(applied[6][1], actions[4][1])
    with pytest.raises(ValueError, match="decision_steps"):
        AdversarialWind(2, WIND, decision_steps=0)


def test_team_b_learns_one_sample_per_complete_decision(tmp_path, monkeypatch):
    cfg = config.TrainConfig(num_envs=3, rollout_steps=10, total_steps=30, out=str(tmp_path), wind_decision_steps=4)
    trainer = train.Trainer(cfg)
    try:
        obs = trainer.env.set_stage(2)  # the wind blows and Team B learns (Table 1)
        trainer.stage = 2
        seen = {}
        real = trainer_module.happo_update

        def spy(team, team_batch, gen, trainable=None):
            seen[team.name] = team_batch["adv"].shape[0]
            return real(team, team_batch, gen, trainable)

        monkeypatch.setattr(trainer_module, "happo_update", spy)
        batch, _, _ = trainer.rollout(obs)
        trainer.update(batch)
    finally:
        trainer.env.close()
    learn = batch["learn"]["B"]
    assert seen == {"A": 30, "B": int(learn.sum())} and 0 < learn.sum() < 30
    assert (learn <= batch["decides"]).all()
    last_decision = [np.flatnonzero(batch["decides"][:, n])[-1] for n in range(3)]
    kept = np.array([batch["act"]["wind"][t, n] for n, t in enumerate(last_decision)])
    assert np.array_equal(trainer.env.wind.held, np.clip(kept, -1, 1))  # the env holds the recorded action
