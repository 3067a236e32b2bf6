"""The wind adversary's diagnostics and constant winds (adversary.py), the Beta wind actor
(networks.BetaActor), attack.csv's merge rule and the stage-3 snapshots with their attack, the
last two end to end on tiny runs in real PyBullet."""

import dataclasses
import os

import numpy as np
import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import adversary
import attack
import attack_rows
import harlac
import happo
import networks
import population
import progress
import runs
from config import TrainConfig, team_happo, with_member
from test_happo import make_batch
from train import Trainer, passes_multiple
from wind import target_wind

SEEDS = st.integers(0, 2**32 - 1)


def test_a_constant_corner_reads_saturated_with_no_spread():
    """A wind that blows one corner whatever the state: saturated 1, spread 0, and its draws
    (the corner plus noise) clipped where they pass the edge."""
    mean = np.tile([1.0, -1.0, 1.0], (200, 1))
    sampled = mean + np.random.default_rng(0).normal(0.0, 0.5, mean.shape)
    d = adversary.diagnostics(mean, sampled, 13.0)
    assert d["wind_saturated"] == 1.0 and d["wind_spread"] == 0.0
    assert d["wind_clipped"] == pytest.approx(np.mean(np.abs(sampled) > 1.0))
    assert 0.4 < d["wind_clipped"] < 0.6  # half of the draws of a mean at the edge pass it


@given(SEEDS, st.floats(0.1, 0.9))
def test_a_wind_that_follows_the_state_spreads_and_does_not_saturate(seed, gain):
    """A linear actor, mean = gain x state (inside the box): no saturation, a spread equal to
    the per-axis std of its means, and no clipping of draws that stay inside."""
    states = np.random.default_rng(seed).uniform(-1.0, 1.0, (500, 3))
    mean = gain * states
    d = adversary.diagnostics(mean, mean, 10.0)
    assert d["wind_saturated"] == 0.0 and d["wind_clipped"] == 0.0
    assert d["wind_spread"] == pytest.approx(np.mean(np.std(mean, axis=0)))
    assert d["wind_spread"] > 0.2 * gain
    assert d["wind_target_mps"] == pytest.approx(np.mean(np.linalg.norm(target_wind(mean, 10.0), axis=1)))


def test_the_played_state_of_a_constant_wind_and_of_one_that_follows_the_state():
    """Per axis: a constant corner has no spread and is all at the edge; a wind whose x follows
    the state spreads on x only."""
    const = adversary.played_state(np.tile([1.0, 1.0, -1.0], (50, 1)))
    assert const == {"wind_saturated": 1.0, "wind_spread_x": 0.0, "wind_spread_y": 0.0, "wind_spread_z": 0.0,
                     "wind_member_means": "", "wind_member_spread": ""}
    x = np.linspace(-0.5, 0.5, 101)
    follows = adversary.played_state(np.stack([x, np.full_like(x, 0.3), np.full_like(x, -0.2)], axis=1))
    assert follows["wind_saturated"] == 0.0 and follows["wind_spread_x"] == pytest.approx(np.std(x))
    assert follows["wind_spread_y"] == pytest.approx(0.0, abs=1e-12)


def test_a_population_of_three_constant_corners_spreads_pooled_but_not_within_a_member():
    """Env i played by member i % 3, each member one constant corner: the pooled spread counts
    the members' differences, the within-member spread is 0, and each member's mean is its corner."""
    corners = np.array([[1.0, 1.0, 1.0], [-1.0, 1.0, -1.0], [1.0, -1.0, -1.0]])
    means = np.tile(corners[np.arange(6) % 3], (40, 1, 1))  # (T=40, N=6, 3)
    state = adversary.played_state(means, members=3)
    assert state["wind_member_spread"] == "0.000 0.000 0.000" and state["wind_saturated"] == 1.0
    assert state["wind_spread_x"] > 0.9 and state["wind_spread_y"] > 0.9
    assert state["wind_member_means"] == "+1.00 +1.00 +1.00 | -1.00 +1.00 -1.00 | +1.00 -1.00 -1.00"
    one = adversary.played_state(means)  # read as one agent: no member columns
    assert one["wind_member_means"] == "" and one["wind_spread_x"] == state["wind_spread_x"]


def test_diagnostics_of_no_decision_are_nan():
    assert all(np.isnan(v) for v in adversary.diagnostics(np.zeros((0, 3)), np.zeros((0, 3)), 13.0).values())


def test_the_corners_are_the_8_sign_patterns_held_at_every_step():
    signs = np.array(list(adversary.CORNERS.values()))
    assert signs.shape == (8, 3) and len({tuple(s) for s in signs}) == 8 and set(np.abs(signs).ravel()) == {1.0}
    for name, s in adversary.CORNERS.items():
        assert name == "corner" + "".join("+" if x > 0 else "-" for x in s)
        wind = adversary.corner_wind(name)(({"wind": np.zeros((5, 19))}))
        np.testing.assert_array_equal(wind, np.tile(s, (5, 1)))


def row(wind, success, step=100, sigma=7.0):
    return {"method": "harl-ac", "wind": wind, "corner": "", "sigma": sigma, "success": success,
            "checkpoint_step": step}


def test_attack_rows_merge_keeping_other_winds_checkpoints_and_sigmas():
    """A new row replaces only its own (checkpoint, sigma, wind); the worst corner is made anew
    for each checkpoint and sigma from the corners present after the merge."""
    corners = [row(name, 0.9 - 0.01 * k) for k, name in enumerate(adversary.CORNERS)]  # corner--- lowest
    old = attack_rows.with_worst_corner([row("zero", 0.9), *corners, row("zero", 0.5, step=50),
                                    *[{**r, "sigma": 4.0} for r in corners[:7]]])
    worst = {(r["checkpoint_step"], r["sigma"]): r for r in old if r["wind"] == attack.WORST_CORNER}
    assert worst[(100, 7.0)]["corner"] == "corner---" and worst[(100, 7.0)]["success"] == pytest.approx(0.83)
    assert set(worst) == {(100, 7.0)}  # 7 corners at sigma 4 make no worst corner
    merged = attack_rows.merge_rows(old, [row("corner---", 0.95), row("corner+-+", 0.75)])
    keys = [attack_rows.row_key(r) for r in merged]
    assert len(keys) == len(set(keys))  # every condition once
    by = {attack_rows.row_key(r): r for r in merged}
    kit = (4.0, 4.0)  # rows without the wind model's columns: the kit's default model
    assert by[(100, 7.0, kit, "corner---")]["success"] == 0.95 and by[(100, 7.0, kit, "zero")]["success"] == 0.9
    assert by[(50, 7.0, kit, "zero")]["success"] == 0.5
    assert by[(100, 7.0, kit, attack.WORST_CORNER)]["corner"] == "corner+-+"
    gusty = [{**r, "tau_mean_s": 0.5, "a_max_mps2": 16.0, "success": 0.5} for r in corners]  # another wind model
    both = attack_rows.merge_rows(merged, gusty)
    assert len(both) == len(merged) + 9  # its 8 corners and its own worst corner, beside the others
    assert {attack_rows.row_key(r): r for r in both}[(100, 7.0, kit, "corner---")]["success"] == 0.95


@given(arrays(np.float32, (6, 3), elements=st.floats(-0.99, 0.99).map(np.float32)), SEEDS)
def test_the_beta_actor_is_a_beta_density_on_the_box(actions, seed):
    """log pi(a) = log Beta((a + 1) / 2; alpha, beta) - log 2 per axis, with alpha, beta =
    1 + softplus of the network's output; its mean is 2 alpha / (alpha + beta) - 1."""
    torch.manual_seed(seed % 2**31)
    actor = networks.BetaActor(4, 3, happo.HAPPOConfig(hidden=(8,), distribution="beta"))
    torch.nn.init.normal_(actor.shape_net[-1].weight, std=2.0)  # shapes away from their start
    obs = torch.randn(6, 4)
    a = torch.as_tensor(actions)
    with torch.no_grad():
        alpha, beta = actor.shapes(obs)
        logp, mean = actor.log_prob(obs, a), actor.mean(obs)
    assert (alpha >= 1).all() and (beta >= 1).all()
    want = torch.distributions.Beta(alpha.double(), beta.double()).log_prob((a.double() + 1) / 2) - np.log(2)
    np.testing.assert_allclose(logp, want.sum(-1), rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(mean, 2 * alpha / (alpha + beta) - 1, atol=1e-6)
    draws = actor.sample(obs.repeat(50, 1))
    assert draws.shape == (300, 3) and (draws.abs() <= 1).all()


def test_a_new_beta_actor_is_centred_with_std_about_one_half():
    actor = population.make_actor(19, 3, happo.HAPPOConfig(distribution="beta"))
    assert isinstance(actor, networks.BetaActor)
    obs = torch.randn(4000, 19)
    draws = actor.sample(obs)
    with torch.no_grad():
        assert abs(float(actor.mean(obs).mean())) < 0.01
    assert float(draws.std()) == pytest.approx(0.48, abs=0.03)
    assert isinstance(population.make_actor(19, 3, happo.HAPPOConfig()), networks.Actor)


def test_progress_rows_hold_the_winds_diagnostics_of_its_decisions():
    """In stage 2 a harl-ac iteration logs the wind's diagnostics over its decision steps: the
    diagnostics of the batch's own means and draws there."""
    trainer = Trainer(TrainConfig(num_envs=4, rollout_steps=30, wind_decision_steps=5, out="unused"))
    try:
        trainer.stage = 2
        batch, _ = trainer.rollout(trainer.env.set_stage(2, 4.0))[:2]
        got = progress.adversary_row(trainer, batch)
        decides = batch["decides"]
        assert decides.sum() == 4 * 6  # a decision every 5 of 30 steps in each of 4 envs
        want = adversary.diagnostics(batch["wind_mean"][decides], batch["act"]["wind"][decides], 10.0)
        assert got == want and set(got) == set(adversary.DIAGNOSTIC_KEYS)
        trainer.stage = 1
        batch = trainer.rollout(trainer.env.set_stage(1, 0.0))[0]
        assert progress.adversary_row(trainer, batch) == {}  # no wind, nothing learned
    finally:
        trainer.env.close()


def test_passes_multiple():
    assert passes_multiple(200, 64, 100) and not passes_multiple(190, 64, 100) and passes_multiple(100, 64, 100)


def test_snapshots_hold_the_actors_and_an_attack_covers_each(tmp_path):
    """A run saves its actors every snapshot_every env steps of stage 3 (Baseline SS4 trains in
    stage 3 from the start); ``attack --snapshots`` plays each, into one attack.csv with a row
    per snapshot and wind and each snapshot's worst corner."""
    out = tmp_path / "run"
    assert harlac.main(["train", "--method", "baseline-ss4", "--num-envs", "4", "--rollout-steps", "16",
                        "--total-steps", "256", "--snapshot-every", "128", "--out", str(out), "--no-progress"]) == 0
    found = runs.snapshots(str(out))
    assert [os.path.basename(p) for p in found] == ["snapshot_step128.pt", "snapshot_step256.pt"]
    state = runs.load_checkpoint(found[0])
    assert set(state["teams"]["A"]) == {"actor_drone", "actor_arm"} and state["env_step"] == 128
    assert os.path.getsize(found[0]) < 400_000
    winds = ["zero", *adversary.CORNERS]
    assert harlac.main(["attack", str(out), "--snapshots", "--winds", *winds, "--episodes", "4", "--num-envs", "4",
                        "--sigma", "7", "--no-progress"]) == 0
    rows = runs.read_csv(out / "attack.csv")
    assert sorted((int(r["checkpoint_step"]), r["wind"]) for r in rows) == [
        (step, w) for step in (128, 256) for w in sorted(winds + [attack.WORST_CORNER])]
    for step in ("128", "256"):
        mine = [r for r in rows if r["checkpoint_step"] == step]
        worst = next(r for r in mine if r["wind"] == attack.WORST_CORNER)
        corners = {r["wind"]: float(r["success"]) for r in mine if r["wind"].startswith("corner")}
        assert worst["corner"] in corners and float(worst["success"]) == min(corners.values())
    again, stopped = attack.attack_snapshots(str(out), ["zero", "push-away"], sigma=7, episodes=4, num_envs=4,
                                             progress=False)
    assert not stopped and sorted((r["checkpoint_step"], r["wind"]) for r in again) == [
        (128, "push-away"), (256, "push-away")]  # zero was played: a second attack plays only what is missing
    assert len(runs.read_csv(out / "attack.csv")) == len(rows) + 2


@given(SEEDS, st.sampled_from(["gaussian", "beta"]))
def test_a_population_plays_each_row_by_its_member_and_learns_from_its_rows_only(seed, distribution):
    """Row i of a batch is member argmax(one-hot)'s: its log-probability, mean and entropy are
    that member's own; a loss over rows of member 0 alone leaves the others' gradients zero."""
    torch.manual_seed(seed % 2**31)
    cfg = happo.HAPPOConfig(hidden=(8,), distribution=distribution, members=3)
    pop = population.make_actor(19 + 3, 3, cfg)
    assert isinstance(pop, population.PopulationActor) and len(pop.members) == 3
    obs = torch.as_tensor(with_member(np.random.default_rng(seed).normal(size=(6, 19)), 3), dtype=torch.float32)
    act = pop.sample(obs)
    z = pop.inputs(obs)
    for i in range(6):
        member = pop.members[i % 3]
        x = z[i:i + 1, :19]
        assert torch.allclose(pop.log_prob(z[i:i + 1], act[i:i + 1], normalized=True),
                              member.log_prob(x, act[i:i + 1], normalized=True), atol=1e-6)
        assert torch.allclose(pop.mean(z[i:i + 1], normalized=True), member.mean(x, normalized=True), atol=1e-6)
    rows = torch.tensor([0, 3])  # envs 0 and 3: member 0
    pop.log_prob(obs[rows], act[rows]).sum().backward()
    grads = [sum(float(p.grad.abs().sum()) if p.grad is not None else 0.0 for p in m.parameters())
             for m in pop.members]
    assert grads[0] > 0 and grads[1] == 0 and grads[2] == 0


def test_with_member_appends_each_envs_member_one_hot():
    obs = np.zeros((2, 5, 19))  # (T, N, obs)
    out = with_member(obs, 3)
    assert out.shape == (2, 5, 22)
    np.testing.assert_array_equal(out[1, :, 19:].argmax(-1), [0, 1, 2, 0, 1])
    assert with_member(obs, 1) is obs


def test_the_mean_penalty_is_zero_inside_and_holds_a_pushed_mean_at_its_bound():
    """``mean_excess`` is (|u| - 2)^2 beyond the bound and 0 inside. Under a surrogate that
    always pays a larger x action, the pre-activation u of the x mean walks on past the bound
    without the penalty (tanh u barely moving: the mean would need as long to come back) and
    stays at it with the penalty."""
    def pushed(penalty, updates=20):
        torch.manual_seed(0)
        team = happo.Team("B", {"wind": (4, 3)}, 4, happo.HAPPOConfig(hidden=(8,), mean_penalty=penalty))
        actor = team.actors["wind"]
        with torch.no_grad():
            actor.mean_net[-1].bias.copy_(torch.tensor([1.9, 0.0, 0.0]))
        for i in range(updates):
            batch = make_batch(team, 128, i, 4)
            batch["adv"] = batch["act"]["wind"][:, 0].clone()  # a push along +x always pays
            happo.happo_update(team, batch, torch.Generator().manual_seed(i))
        with torch.no_grad():
            return actor, float(actor.mean_net(torch.randn(256, 4))[:, 0].mean())

    actor, held = pushed(1.0)
    _, walked = pushed(0.0)
    assert 1.9 < held < 2.1 < 2.25 < walked
    with torch.no_grad():
        actor.mean_net[-1].weight.zero_()
        actor.mean_net[-1].bias.copy_(torch.tensor([5.0, -5.0, 0.5]))
        np.testing.assert_allclose(actor.mean_excess(torch.randn(8, 4)), np.tile([9.0, 9.0, 0.0], (8, 1)), atol=1e-4)


def test_crowding_sums_each_pairs_shortfall_from_the_gap():
    """Members whose means sit at 0, 0.15 and 0.75 on x (tanh of a bias, weights 0): with a gap
    of 1 the pairs pay 0.85 + 0.25 + 0.4, with a gap of 2 1.85 + 1.25 + 1.4, with 0.5 nothing
    but the first pair's 0.35."""
    pop = population.make_actor(4 + 3, 3, happo.HAPPOConfig(hidden=(8,), members=3))
    with torch.no_grad():
        for member, x in zip(pop.members, (0.0, 0.15, 0.75)):
            member.mean_net[-1].weight.zero_()
            member.mean_net[-1].bias.copy_(torch.tensor([float(np.arctanh(x)), 0.0, 0.0]))
    obs = torch.as_tensor(with_member(np.random.default_rng(0).normal(size=(5, 4)), 3), dtype=torch.float32)
    d = pop.dist(obs)
    np.testing.assert_allclose(d.crowding(1.0).detach(), np.full(5, 1.5), atol=1e-5)
    np.testing.assert_allclose(d.crowding(2.0).detach(), np.full(5, 4.5), atol=1e-5)
    np.testing.assert_allclose(d.crowding(0.5).detach(), np.full(5, 0.35), atol=1e-5)


@pytest.mark.parametrize("coef", [0.0, 1.0])
def test_crowding_coef_parts_members_that_start_as_one(coef):
    """Three members with the same weights but for a nudge of 1e-3 on the head's bias, updated on
    advantages of 0 (the surrogate pays nothing): without the crowding penalty they stay within
    0.01 of one mean; with it, every pair parts to the gap (1) at all of the batch's states. A
    single agent cannot be given the penalty."""
    torch.manual_seed(0)
    cfg = happo.HAPPOConfig(hidden=(8,), members=3, crowding_coef=coef, actor_lr=2e-3)
    team = happo.Team("B", {"wind": (4 + 3, 3)}, 4, cfg)
    pop = team.actors["wind"]
    with torch.no_grad():
        for m in pop.members[1:]:
            m.load_state_dict(pop.members[0].state_dict())
            m.mean_net[-1].bias.add_(1e-3 * torch.randn(3))  # exactly one mean would have no gradient to part
    g = torch.Generator().manual_seed(1)
    obs = torch.as_tensor(with_member(torch.randn(96, 4, generator=g).numpy(), 3), dtype=torch.float32)
    act = pop.sample(obs)
    batch = dict(obs={"wind": obs}, act={"wind": act}, logp={"wind": pop.log_prob(obs, act).detach()},
                 critic_obs=torch.randn(96, 4, generator=g), adv=torch.zeros(96), ret=torch.randn(96, generator=g),
                 v_old=torch.randn(96, generator=g))
    for i in range(30):
        happo.happo_update(team, batch, torch.Generator().manual_seed(i))
    with torch.no_grad():
        means = [m.mean(obs[:, :4]) for m in pop.members]
        closest = min(float(((means[j] - means[k]) ** 2).sum(-1).sqrt().min()) for j in range(3) for k in range(j + 1, 3))
    assert (closest > 0.95) if coef else (closest < 0.01)
    with pytest.raises(ValueError, match="members"):
        happo.HAPPOConfig(crowding_coef=1.0)


def test_team_b_learns_with_its_own_settings_and_bad_ones_name_the_flag(capsys):
    """``--wind-happo KEY=VALUE``: Team B's HAPPOConfig differs in those fields only; Team A
    keeps the run's; an unknown field or a bad value is a one-line error naming the flag."""
    cfg, _, _, _ = harlac.parse_train_args(["--wind-happo", "distribution=beta", "entropy_coef=0.06", "members=3",
                                            "--out", "unused"])
    b, a = team_happo(cfg, "B"), team_happo(cfg, "A")
    assert (b.distribution, b.entropy_coef, b.members) == ("beta", 0.06, 3) and a == cfg.team_a_happo == happo.HAPPOConfig()
    assert dataclasses.replace(b, distribution="gaussian", entropy_coef=0.006, members=1) == a
    for bad in (["members=0"], ["colour=red"], ["distribution=normal"], ["nothing"]):
        with pytest.raises(SystemExit):
            harlac.parse_train_args(["--wind-happo", *bad, "--out", "unused"])
        assert "--wind-happo" in capsys.readouterr().err


def test_a_population_run_trains_and_its_attack_reports_each_member(tmp_path):
    """A tiny harl-ac run with ``--wind-happo members=3`` trains end to end; its own wind, played
    by attack, gives each member's average mean action and the spread within a member."""
    out = tmp_path / "pop"
    assert harlac.main(["train", "--method", "harl-ac", "--wind-happo", "members=3", "--num-envs", "6",
                        "--rollout-steps", "25", "--total-steps", "300", "--out", str(out), "--no-progress"]) == 0
    assert harlac.main(["attack", str(out), "--winds", "zero", "learned", "--episodes", "6", "--num-envs", "6",
                        "--sigma", "7", "--no-progress"]) == 0
    rows = {r["wind"]: r for r in runs.read_csv(out / "attack.csv")}
    members = rows["learned"]["wind_member_means"].split(" | ")
    assert len(members) == 3 and all(len(m.split()) == 3 for m in members)
    assert len(rows["learned"]["wind_member_spread"].split()) == 3 and rows["zero"]["wind_member_means"] == ""


def test_wind_candidates_tells_a_varying_wind_from_one_constant():
    """experiments.wind_candidates' test of one attack row of the own wind: a spread of 0.2 on
    two axes varies with the states; a population's members apart by 0.5 on some axis each
    blow their own direction; one corner, or members that blow the same one, do neither."""
    import importlib
    candidates = importlib.import_module("experiments.wind_candidates.__main__")
    one = {"wind_spread_x": 0.25, "wind_spread_y": 0.21, "wind_spread_z": 0.0, "wind_member_means": ""}
    assert candidates.varying(one) == (True, "states")
    assert candidates.varying({**one, "wind_spread_y": 0.19}) == (False, "")
    apart = {**one, "wind_member_means": "+1.00 +1.00 +1.00 | -1.00 +1.00 +1.00 | +1.00 +0.40 +1.00",
             "wind_member_spread": "0.010 0.000 0.020"}  # the pooled spread counts the members: not read
    assert candidates.varying(apart) == (True, "members")
    same = {**apart, "wind_member_means": "+1.00 +1.00 +1.00 | +0.90 +1.00 +1.00 | +1.00 +0.60 +1.00"}
    assert candidates.varying(same) == (False, "")
    assert candidates.varying({**same, "wind_member_spread": "0.300 0.000 0.200"}) == (True, "states")
