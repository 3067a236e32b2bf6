"""The wind population's search (search.py): a mirrored copy is the source's wind with one axis
negated at every state, the exploit / explore step replaces the weakest member only when due and
only across the margin, and a run with it trains through the real loop and logs its checks."""

import importlib

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

import catch_env as ce
from config import TrainConfig, team_b_agents, team_happo
from happo import Team
from progress import SEARCH_KEYS, progress_keys
from search import MemberSearch, copy_mirrored, head
from train import Trainer

CFG = TrainConfig(method="harl-ac", out="unused")


def wind_team(seed=0):
    torch.manual_seed(seed)
    return Team("B", team_b_agents(3), 22, team_happo(CFG, "B"))


def stepped(team, seed=0):
    """The team after one Adam step of its wind actor (so that its optimizer holds moments)."""
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(30, ce.WIND_OBS_DIM + 3, generator=g)
    x[:, -3:] = torch.eye(3)[torch.arange(30) % 3]
    actor, opt = team.actors["wind"], team.actor_opts["wind"]
    loss = -actor.dist(x).log_prob(torch.rand(30, 3, generator=g) * 2 - 1).sum()
    opt.zero_grad()
    loss.backward()
    opt.step()
    return team


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 2), st.integers(0, 2), st.integers(0, 2), st.integers(0, 1000))
def test_a_mirrored_copy_blows_the_sources_wind_with_one_axis_negated(source, target, axis, seed):
    team = stepped(wind_team(seed), seed)
    actor, opt = team.actors["wind"], team.actor_opts["wind"]
    if source == target:
        return
    z = torch.randn(16, ce.WIND_OBS_DIM, generator=torch.Generator().manual_seed(seed))
    before = actor.members[source].mean(z, normalized=True).detach()
    copy_mirrored(actor.members[source], actor.members[target], axis, opt)
    after = actor.members[target].mean(z, normalized=True).detach()
    sign = torch.ones(3)
    sign[axis] = -1.0
    torch.testing.assert_close(after, before * sign, rtol=0, atol=0)
    torch.testing.assert_close(actor.members[target].log_std, actor.members[source].log_std, rtol=0, atol=0)
    for name in ("weight", "bias"):  # the first moment mirrored alike, the second as it is
        s, t = opt.state[getattr(head(actor.members[source]), name)], opt.state[getattr(head(actor.members[target]), name)]
        torch.testing.assert_close(t["exp_avg"][axis], -s["exp_avg"][axis], rtol=0, atol=0)
        torch.testing.assert_close(t["exp_avg_sq"], s["exp_avg_sq"], rtol=0, atol=0)
    opt.step()  # the optimizer still steps every member


def tallied(search, successes, episodes=40):
    """Record ``episodes`` episodes per member with the given success counts (member k: env k)."""
    for k, s in enumerate(successes):
        search.record(np.full(episodes, k), np.r_[np.ones(s), np.zeros(episodes - s)])


def test_the_step_replaces_the_weakest_by_the_hardest_mirrored_only_when_due_and_past_the_margin():
    team = wind_team()
    actor = team.actors["wind"]
    search = MemberSearch(3, every=2, margin=0.1, seed=0)
    tallied(search, [30, 38, 34])  # Team A's success 0.75 / 0.95 / 0.85: member 1 the weakest, 0 the hardest
    np.testing.assert_allclose(search.rates(), [0.75, 0.95, 0.85])
    assert search.step(actor, team.actor_opts["wind"]) is None  # the first iteration: not due
    z = torch.randn(8, ce.WIND_OBS_DIM)
    hardest = actor.members[0].mean(z, normalized=True).detach()
    move = search.step(actor, team.actor_opts["wind"])
    assert (move["weakest"], move["hardest"]) == (1, 0) and move["gap"] == pytest.approx(0.2)
    new = actor.members[1].mean(z, normalized=True).detach()
    assert torch.equal(new[:, move["axis"]], -hardest[:, move["axis"]])
    assert np.isnan(search.rates()).all()  # the tallies restart after a check
    tallied(search, [30, 33, 32])  # a gap of 0.075 < 0.1: nothing moves
    search.step(actor, team.actor_opts["wind"])
    assert search.step(actor, team.actor_opts["wind"]) is None


def test_the_searchs_draws_resume_where_they_stopped():
    a, b = MemberSearch(3, 1, 0.0, seed=4), MemberSearch(3, 1, 0.0, seed=4)
    a.rng.integers(3, size=5)
    b.load_state_dict(a.state_dict())
    assert a.rng.integers(3, size=20).tolist() == b.rng.integers(3, size=20).tolist()


def test_a_search_needs_a_wind_population():
    with pytest.raises(ValueError, match="--wind-search exploit"):
        TrainConfig(method="harl-ac", wind_search="exploit", wind_happo={"members": 1}, out="x")
    with pytest.raises(ValueError, match="--wind-search exploit"):
        TrainConfig(method="dr", wind_search="exploit", out="x")
    with pytest.raises(ValueError, match="--wind-search must be one of none, exploit"):
        TrainConfig(method="harl-ac", wind_search="psro", out="x")
    assert not set(SEARCH_KEYS) & set(progress_keys(TrainConfig(out="x")))


def test_a_stage_3_iteration_with_the_search_tallies_its_episodes_by_member_and_logs_each_check():
    """The real loop (PyBullet, HAPPO updates) in stage 3 with a check every 2 iterations: the
    episodes tallied are the rollout's, attributed to member env % 3, and each check's row says
    Team A's success against each member."""
    cfg = TrainConfig(method="harl-ac", num_envs=6, rollout_steps=128, wind_decision_steps=25, out="unused",
                      wind_search="exploit", wind_search_every=2, wind_search_margin=0.0)
    trainer = Trainer(cfg)
    trainer.stage, trainer.sigma = 3, 7.0
    obs = trainer.env.set_stage(3, 7.0)
    try:
        ended = []
        for i in range(4):
            batch, outcomes, _, obs = trainer.iterate(obs)
            assert len(batch["ended_env"]) == len(outcomes)
            ended.append(batch["ended_env"] % 3)
            if i % 2 == 0:
                assert trainer.search_log == {} and trainer.search.episodes.sum() == len(outcomes)
            else:
                rates = [float(r) if r != "nan" else np.nan for r in trainer.search_log["member_success"].split()]
                assert len(rates) == 3 and "search_move" in trainer.search_log
                assert sum(np.isfinite(rates)) == len(set(np.concatenate(ended[-2:]).tolist()))
        assert trainer.state_dict()["search"]["iterations"] == 0
    finally:
        trainer.env.close()


def test_the_gate_takes_the_harder_of_the_population_and_its_hardest_member():
    from attack_rows import own_wind
    row = lambda w, s: {"wind": w, "success": str(s)}  # noqa: E731
    have = {"learned": row("learned", 0.9), "learned-m0": row("learned-m0", 0.95), "learned-m1": row("learned-m1", 0.8)}
    members = ["learned-m0", "learned-m1"]
    assert own_wind(have, members) == (have["learned-m1"], have["learned-m1"])
    assert own_wind({**have, "learned-m1": row("learned-m1", 0.99)}, members)[1] == have["learned"]
    assert own_wind({"learned": have["learned"], "learned-m0": have["learned-m0"]}, members) == (None, have["learned"])
    assert own_wind({"learned": have["learned"]}, []) == (None, have["learned"])


def test_the_gate_table_passes_a_run_at_6_of_8_and_fails_it_once_3_snapshots_miss():
    """``experiments.gate``'s summary of several runs: yes at >= 6 of 8 at or below the worst
    corner, no once 3 played snapshots miss (6 can no longer be reached), open otherwise."""
    table = importlib.import_module("experiments.gate.__main__").gate_table
    rows = lambda yes, no, blank: [{"holds": h} for h in ["yes"] * yes + ["no"] * no + [""] * blank]  # noqa: E731
    text = table({"a": rows(6, 2, 0), "b": rows(5, 3, 0), "c": rows(4, 2, 2), "d": rows(3, 3, 2), "e": rows(5, 0, 3)}, 512)
    rows = {line.split(" | ")[0].strip("| "): line.split(" | ")[-1].strip(" |") for line in text.splitlines()[2:7]}
    assert rows == {"a": "yes", "b": "no", "c": "open", "d": "no", "e": "open"}
    assert "(2 not played)" in text and "(3 not played)" in text and text.endswith("the gate holds in 1 of 5 runs")


def test_a_scaled_corner_holds_that_fraction_of_the_corner_in_every_env():
    """``adversary.corner_wind(name, scale)`` (``experiments.corner_scale``'s wind): scale x the
    corner's signs, in every env, at every step; scale 1 the corner itself."""
    from adversary import CORNERS, corner_wind
    wind = corner_wind("corner+-+", 0.964)
    a = wind({"wind": np.zeros((5, 22))})
    np.testing.assert_allclose(a, np.tile([0.964, -0.964, 0.964], (5, 1)))
    a[0] = 0.0  # a copy: the next step's action is whole
    np.testing.assert_allclose(wind({"wind": np.zeros((2, 22))}), np.tile([0.964, -0.964, 0.964], (2, 1)))
    assert np.array_equal(corner_wind("corner--+")({"wind": np.zeros((3, 22))}), np.tile(CORNERS["corner--+"], (3, 1)))
