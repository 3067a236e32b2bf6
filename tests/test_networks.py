"""Tests of happo.py's networks (Appendix B): the running normalisers (parallel Welford against
one-shot statistics, the round trip, their survival through save and load), the actor's set-up
(orthogonal init, the tanh-bounded mean, the log-std, its cap and PKU HARL's sigmoid std), and a
team's state dict round trip. The update itself (the HAPPO factor M, the clipped surrogate, GAE,
the value loss, a learning test) is tested in test_happo.py.
"""

import dataclasses
import io

import numpy as np
import pytest
import torch
from hypothesis import assume, example, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import happo
import networks
import population
from test_happo import SEEDS, SMALL, make_batch

BATCHES = st.lists(st.integers(1, 40), min_size=1, max_size=6)


@given(BATCHES, st.integers(1, 4), st.floats(-50.0, 50.0), st.floats(0.01, 20.0), SEEDS)
@example([1, 1, 1], 1, 0.0, 1.0, 0)
def test_running_norm_is_welford(sizes, dim, loc, scale, seed):
    """Appendix B value/feature normalisation via parallel Welford (Chan et al.): updating
    with several batches gives the mean and (population) variance of their concatenation,
    up to the eps-weighted prior (mean 0, var 1, count 1e-5) the norm starts from."""
    rng = np.random.default_rng(seed)
    batches = [rng.normal(loc, scale, (n, dim)) for n in sizes]
    norm = networks.RunningNorm(dim)
    for b in batches:
        norm.update(torch.tensor(b))
    x, eps = np.concatenate(batches), norm.eps
    n = len(x)
    mean = x.sum(0) / (n + eps)
    var = (eps * (1.0 + mean**2) + ((x - mean) ** 2).sum(0)) / (n + eps)
    np.testing.assert_allclose(norm.mean.numpy(), mean, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(norm.var.numpy(), var, rtol=1e-7, atol=1e-9)
    assert float(norm.count) == pytest.approx(n + eps, rel=1e-12)
    # against numpy alone: the prior moves the mean by <= eps |m| / n, the variance by
    # <= eps (1 + m^2 + var) / n
    m, v = x.mean(0), x.var(0)
    np.testing.assert_allclose(norm.mean.numpy(), m, rtol=0, atol=2 * eps * np.abs(m).max() / n + 1e-15)
    np.testing.assert_allclose(norm.var.numpy(), v, rtol=0, atol=2 * eps * (1 + m**2 + v).max() / n)


@given(st.integers(1, 4), st.floats(-100.0, 100.0), st.floats(0.01, 50.0), SEEDS)
def test_running_norm_round_trip(dim, loc, scale, seed):
    """Appendix B value normalisation: the critic learns z = (G - mu) / sigma and reports
    mu + sigma z, so with clip=0 denormalize(normalize(x)) = x; with clip=c, |z| <= c."""
    rng = np.random.default_rng(seed)
    x = torch.tensor(rng.normal(loc, scale, (30, dim)), dtype=torch.float32)
    norm = networks.RunningNorm(dim, clip=0.0)
    norm.update(x)
    torch.testing.assert_close(norm.denormalize(norm.normalize(x)), x, rtol=1e-4, atol=1e-4 * scale)
    clipped = networks.RunningNorm(dim, clip=1.0)
    clipped.update(x)
    z = clipped.normalize(x)
    assert float(z.abs().max()) <= 1.0
    if scale >= 0.1:  # var >> eps: a normal sample of 30 has |z| > 1 somewhere, so it is cut
        assert float(z.abs().max()) == 1.0


def test_critic_statistics_survive_save_and_load():
    """DESIGN 9: the normalisers are buffers, so a Critic's state_dict carries the return
    and feature statistics; a fresh critic loaded from it gives identical value() outputs."""
    cfg = happo.HAPPOConfig(hidden=(16, 16))
    torch.manual_seed(0)
    critic = networks.Critic(5, cfg)
    critic.obs_norm.update(torch.randn(200, 5) * 3.0 + 2.0)
    critic.value_norm.update(torch.randn(200, 1) * 50.0 + 100.0)
    buf = io.BytesIO()
    torch.save(critic.state_dict(), buf)
    buf.seek(0)
    state = torch.load(buf, weights_only=True)
    assert {"obs_norm.mean", "obs_norm.var", "obs_norm.count",
            "value_norm.mean", "value_norm.var", "value_norm.count"} <= set(state)
    torch.manual_seed(1)
    fresh = networks.Critic(5, cfg)
    obs = torch.randn(64, 5) * 3.0 + 2.0
    assert not torch.allclose(fresh.value(obs), critic.value(obs))
    fresh.load_state_dict(state)
    assert torch.equal(fresh.value(obs), critic.value(obs))
    assert float(critic.value(obs).mean()) == pytest.approx(100.0, abs=60.0)  # return units


@pytest.mark.parametrize("obs_dim, act_dim, hidden", [(5, 3, (64, 32)), (40, 1, (16, 8))])
def test_actor_orthogonal_init(obs_dim, act_dim, hidden):
    """DESIGN 9: orthogonal init with hidden gain sqrt(2) (W W^T or W^T W = 2 I on the smaller
    dimension), zero biases, head gain 0.01 so the initial action means are tiny."""
    torch.manual_seed(0)
    actor = networks.Actor(obs_dim, act_dim, happo.HAPPOConfig(hidden=hidden))
    linears = [m for m in actor.mean_net if isinstance(m, torch.nn.Linear)]
    assert len(linears) == len(hidden) + 1
    for lin, gain in zip(linears, [np.sqrt(2)] * len(hidden) + [0.01]):
        w = lin.weight.detach().double()
        gram = w @ w.T if w.shape[0] <= w.shape[1] else w.T @ w
        torch.testing.assert_close(gram, gain**2 * torch.eye(len(gram), dtype=torch.float64),
                                   rtol=0, atol=1e-5 * gain**2)
        assert torch.equal(lin.bias, torch.zeros_like(lin.bias))
    obs = torch.randn(256, obs_dim) * 4.0 + 1.0
    actor.obs_norm.update(obs)
    mu, _ = actor.act(obs, deterministic=True)
    assert float(mu.abs().max()) < 0.05
    with torch.no_grad():
        h = actor.mean_net[:-1](actor.obs_norm.normalize(obs))
    assert bool((mu.abs() <= 0.01 * h.norm(dim=-1, keepdim=True) + 1e-6).all())  # Cauchy-Schwarz


@given(st.booleans(), st.floats(0.1, 100.0), SEEDS)
def test_actor_mean_is_tanh_of_the_mlp(bounded, scale, seed):
    """Implementation detail (HAPPOConfig.bounded_mean): the mean is tanh of the MLP output,
    so it stays inside the action box [-1, 1] however large the MLP output grows; without
    it the mean is the MLP output itself."""
    torch.manual_seed(seed)
    actor = networks.Actor(4, 3, happo.HAPPOConfig(hidden=(8,), bounded_mean=bounded))
    with torch.no_grad():
        actor.mean_net[-1].weight.mul_(scale * 100)  # a head that would drive the mean far out
        obs = torch.randn(64, 4, generator=torch.Generator().manual_seed(seed)) * 3
        raw = actor.mean_net(actor.obs_norm.normalize(obs))
        mu, _ = actor.act(obs, deterministic=True)
    if bounded:
        assert float(mu.abs().max()) <= 1.0
    torch.testing.assert_close(mu, torch.tanh(raw) if bounded else raw)


@given(st.integers(1, 6), st.integers(1, 4), st.floats(-2.0, 0.5), SEEDS)
def test_actor_log_std_and_log_prob(obs_dim, act_dim, init_log_std, seed):
    """DESIGN 9: state-independent log-std, initialised to cfg.init_log_std; the joint
    log-probability is the sum over dimensions of the Normal log-density
    -0.5 ((a - mu) / sigma)^2 - log sigma - 0.5 log(2 pi)."""
    torch.manual_seed(seed)
    actor = networks.Actor(obs_dim, act_dim, happo.HAPPOConfig(hidden=(8,), init_log_std=init_log_std, max_log_std=None))
    torch.testing.assert_close(actor.log_std.detach(), torch.full((act_dim,), init_log_std))
    g = torch.Generator().manual_seed(seed)
    obs, act = torch.randn(10, obs_dim, generator=g), torch.randn(10, act_dim, generator=g)
    d = actor.dist(obs)
    assert torch.equal(d.stddev, actor.log_std.exp().expand(10, act_dim))  # same for every obs
    with torch.no_grad():
        mu = torch.tanh(actor.mean_net(actor.obs_norm.normalize(obs)))
        z = (act - mu) / np.exp(init_log_std)
        want = (-0.5 * z**2 - init_log_std - 0.5 * np.log(2 * np.pi)).sum(-1)
        torch.testing.assert_close(actor.log_prob(obs, act), want, rtol=1e-5, atol=1e-5)
    a, logp = actor.act(obs)
    torch.testing.assert_close(logp, actor.log_prob(obs, a).detach())


@given(st.floats(-3.0, 2.0), st.floats(-2.0, 0.5), SEEDS)
def test_log_std_is_capped_and_the_entropy_bonus_cannot_push_past_the_cap(log_std, cap, seed):
    """Implementation detail (HAPPOConfig.max_log_std): the std in force is
    exp(min(log_std, cap)); log-probs and samples use it; beyond the cap the entropy's
    gradient on the parameter is zero, so the bonus no longer grows it."""
    assume(abs(log_std - cap) > 1e-3)  # not on the cap, where float32 rounding decides the side
    torch.manual_seed(seed)
    actor = networks.Actor(3, 2, happo.HAPPOConfig(hidden=(8,), max_log_std=cap))
    with torch.no_grad():
        actor.log_std.fill_(log_std)
    obs = torch.randn(16, 3, generator=torch.Generator().manual_seed(seed))
    d = actor.dist(obs)
    torch.testing.assert_close(d.stddev, torch.full((16, 2), float(np.exp(min(log_std, cap)))))
    a, logp = actor.act(obs)
    torch.testing.assert_close(logp, actor.log_prob(obs, a).detach())
    actor.zero_grad()
    d.entropy().sum().backward()
    grad = float(actor.log_std.grad.abs().max())
    assert (grad == 0.0) if log_std > cap else (grad > 0.0)


# --- Team checkpoint ----------------------------------------------------------------------


def assert_nested_equal(a, b):
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            assert_nested_equal(a[k], b[k])
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            assert_nested_equal(x, y)
    elif isinstance(a, torch.Tensor):
        assert torch.equal(a, b)
    else:
        assert a == b


def test_team_state_dict_round_trip():
    """DESIGN 9 (checkpoints): a Team's state_dict restores every actor (deterministic actions
    identical), the critic and its normalisers, and the Adam states, so training resumes
    bit for bit: one more update from the loaded team equals one from the original."""
    torch.set_num_threads(1)
    agents = {"drone": (6, 2), "arm": (4, 3)}
    torch.manual_seed(0)
    team = happo.Team("A", agents, 10, SMALL)
    for it in range(2):
        batch = make_batch(team, 32, seed=it, critic_dim=10)
        for a, m in team.actors.items():
            m.obs_norm.update(batch["obs"][a])
        happo.happo_update(team, batch, torch.Generator().manual_seed(it))
    buf = io.BytesIO()
    torch.save(team.state_dict(), buf)
    buf.seek(0)
    torch.manual_seed(1)
    fresh = happo.Team("A", agents, 10, SMALL)
    obs = {a: torch.randn(16, o) * 2.0 for a, (o, _) in agents.items()}
    drone_mean = lambda t: t.actors["drone"].act(obs["drone"], deterministic=True)[0]  # noqa: E731
    assert not torch.equal(drone_mean(fresh), drone_mean(team))
    fresh.load_state_dict(torch.load(buf, weights_only=True))
    for a in agents:
        assert torch.equal(fresh.actors[a].act(obs[a], True)[0], team.actors[a].act(obs[a], True)[0])
        assert fresh.actor_opts[a].state_dict()["state"]  # Adam moments present, not empty
        assert_nested_equal(fresh.actor_opts[a].state_dict(), team.actor_opts[a].state_dict())
    assert_nested_equal(fresh.critic_opt.state_dict(), team.critic_opt.state_dict())
    critic_obs = torch.randn(16, 10)
    assert torch.equal(fresh.critic.value(critic_obs), team.critic.value(critic_obs))
    batch = make_batch(team, 32, seed=9, critic_dim=10)
    for t in (team, fresh):
        happo.happo_update(t, batch, torch.Generator().manual_seed(9))
    for k, m in team.modules().items():
        assert_nested_equal(fresh.modules()[k].state_dict(), m.state_dict())


# --- Learning (Zhong et al. 2024: monotonic improvement of the joint return) -------------

@given(arrays(np.float32, 3, elements=st.floats(-30.0, 30.0, width=32)))
def test_the_sigmoid_std_is_bounded_and_its_log_prob_is_the_gaussians(p):
    """std_param "sigmoid" (PKU HARL's DiagGaussian): std = 0.5 sigmoid(p) lies in (0, 0.5],
    starts at 0.5 sigmoid(1) = 0.37, and the actor's log-probability and entropy are those of
    torch.distributions.Normal with that std."""
    cfg = happo.HAPPOConfig(std_param="sigmoid")
    actor = networks.Actor(5, 3, cfg)
    assert torch.allclose(actor.std(), torch.full((3,), 0.5 / (1 + np.exp(-1.0))))
    with torch.no_grad():
        actor.log_std.copy_(torch.as_tensor(p))
    std = actor.std()
    assert (std <= 0.5).all() and (std >= 0).all()
    obs, act = torch.randn(7, 5), torch.randn(7, 3)
    ref = torch.distributions.Normal(actor.mean(obs), 0.5 * torch.sigmoid(torch.as_tensor(p)))
    if (std > 1e-6).all():  # where the std underflows, the log-density is -inf for both
        torch.testing.assert_close(actor.log_prob(obs, act), ref.log_prob(act).sum(-1), rtol=1e-5, atol=1e-4)
        torch.testing.assert_close(actor.std_log(), torch.log(ref.scale[0]))
    a, logp = actor.act(obs)
    assert a.shape == (7, 3) and logp.shape == (7,)


def test_an_unknown_std_param_is_a_clear_error():
    with pytest.raises(ValueError, match="std_param"):
        networks.Actor(5, 3, happo.HAPPOConfig(std_param="softplus"))


WIND_ACTORS = st.sampled_from([(1, "gaussian"), (3, "gaussian"), (3, "beta"), (1, "beta")])


@given(WIND_ACTORS, st.integers(networks.MIN_ROWS, 70), st.floats(0.0, 1.0), st.booleans(), SEEDS)
@example((3, "gaussian"), 64, 0.04, False, 0)
@example((1, "gaussian"), 64, 0.02, False, 1)
def test_an_actor_sampled_on_some_rows_gives_those_rows_of_a_whole_sample(kind, n, share, deterministic, seed):
    """``sample_rows(obs, rows)`` (the wind between its decisions, train.py) is ``sample(obs)[rows]``
    and leaves the random stream where ``sample`` leaves it, so the actors that draw after it see
    the same noise. The rows' numbers agree to float32 rounding (bit for bit on the kit's CPUs,
    ``networks.MIN_ROWS``; the rows' own test is experiments.same_rows), for batches of at least
    ``MIN_ROWS`` rows (a smaller whole batch takes the small-matrix kernel itself)."""
    members, distribution = kind
    from config import with_member
    from hyperparameters import HAPPOConfig
    torch.manual_seed(seed)
    actor = population.make_actor(19 + (members if members > 1 else 0), 3,
                                HAPPOConfig(members=members, distribution=distribution))
    with torch.no_grad():
        for p in actor.parameters():  # means well away from 0, as a trained wind's
            p += 0.3 * torch.randn_like(p)
    rng = np.random.default_rng(seed)
    obs = torch.as_tensor(with_member(rng.normal(0.0, 3.0, (n, 19)), members), dtype=torch.float32)
    rows = np.flatnonzero(rng.random(n) < share)
    state = torch.get_rng_state()
    whole, after_whole = actor.sample(obs, deterministic), torch.randn(8)
    torch.set_rng_state(state)
    some, after_some = actor.sample_rows(obs, rows, deterministic), torch.randn(8)
    assert some.shape == (len(rows), 3)
    assert torch.equal(after_whole, after_some)
    torch.testing.assert_close(some, whole[torch.from_numpy(rows)], rtol=1e-6, atol=1e-6)


def test_a_population_restacks_its_members_after_an_update():
    """``PopulationActor.stacked`` caches the members' stacked layers; a step of the optimiser (or a
    load) changes the parameters, and the next sample must use the new ones."""
    from hyperparameters import HAPPOConfig
    torch.manual_seed(0)
    actor = population.make_actor(22, 3, HAPPOConfig(members=3))
    obs = torch.cat([torch.randn(6, 19), torch.eye(3).repeat(2, 1)], dim=1)
    rows = np.arange(6)
    before = actor.sample_rows(obs, rows, deterministic=True)
    with torch.no_grad():
        actor.members[1].mean_net[-1].bias += 0.5
    after = actor.sample_rows(obs, rows, deterministic=True)
    torch.testing.assert_close(after, actor.sample(obs, deterministic=True), rtol=1e-6, atol=1e-6)
    assert not torch.allclose(before[1::3], after[1::3]) and torch.equal(before[0::3], after[0::3])


@given(st.integers(0, 9), SEEDS)
def test_on_rows_is_the_whole_batchs_rows_for_any_count_of_rows(count, seed):
    """``on_rows(fn, rows, x)`` is ``fn(x)[rows]`` for 0 rows, for fewer than ``MIN_ROWS`` (padded)
    and for more."""
    torch.manual_seed(seed)
    net = networks.mlp(5, [16], 2, 1.0)
    x = torch.randn(12, 5)
    rows = np.sort(np.random.default_rng(seed).permutation(12)[:count])
    out = networks.on_rows(lambda z: networks.run_mlp(net, z), rows, x)
    assert out.shape == (count, 2)
    torch.testing.assert_close(out, networks.run_mlp(net, x)[torch.from_numpy(rows)], rtol=1e-6, atol=1e-6)


@given(st.integers(1, 8), st.integers(1, 130), st.integers(1, 4), SEEDS)
@example(3, 64, 3, 0)
def test_member_noise_draws_what_k_draws_in_turn_draw(k, b, act, seed):
    """``member_noise`` (one draw of (K, B, act) where it can) gives the same numbers as K draws of
    (B, act) in turn, and leaves the random stream where they leave it."""
    torch.manual_seed(seed)
    turns, after_turns = torch.stack([torch.randn(b, act) for _ in range(k)]), torch.randn(5)
    torch.manual_seed(seed)
    once, after_once = population.member_noise(k, b, act), torch.randn(5)
    assert torch.equal(turns, once) and torch.equal(after_turns, after_once)


@given(st.integers(2, 8), SEEDS)
def test_members_started_on_the_corners_hold_them_and_draw_nothing(members, seed):
    """``member_init="corners"``: member k's mean is 0.964 x corner k % 8 (``adversary.CORNERS``'
    order) at any state, and the build leaves torch's stream where a population at 0 leaves it,
    so with the option off nothing downstream moves; members at 0 stay within 0.1 of 0 (the head's
    gain 0.01 times the last hidden layer's norm, which inputs of std 3 take past 5)."""
    import adversary
    from config import with_member
    from hyperparameters import HAPPOConfig
    rng = np.random.default_rng(seed)
    obs = torch.as_tensor(with_member(rng.normal(0.0, 3.0, (4 * members, 19)), members), dtype=torch.float32)
    built = {}
    for init in ("zero", "corners"):
        torch.manual_seed(seed)
        actor = population.make_actor(19 + members, 3, HAPPOConfig(members=members, member_init=init))
        built[init] = (actor.sample(obs, deterministic=True), torch.randn(4))
    (zero, after_zero), (corners, after_corners) = built["zero"], built["corners"]
    assert torch.equal(after_zero, after_corners)
    assert zero.abs().max() < 0.1
    signs = torch.tensor(np.array(list(adversary.CORNERS.values())), dtype=torch.float32)
    expected = np.tanh(networks.MEAN_BOUND) * signs[torch.arange(4 * members) % members % 8]
    torch.testing.assert_close(corners, expected, rtol=0.0, atol=0.01)


@pytest.mark.parametrize("fields, error", [({"members": 1, "member_init": "corners"}, "members of at least 2"),
                                           ({"members": 3, "member_init": "corners", "distribution": "beta"},
                                            "distribution gaussian"),
                                           ({"members": 3, "member_init": "corner"}, "one of zero, corners")])
def test_member_init_corners_needs_a_population_of_bounded_gaussians(fields, error):
    from hyperparameters import HAPPOConfig, happo_config_from_json
    with pytest.raises(ValueError, match=error):
        HAPPOConfig(**fields)
    old = {k: v for k, v in dataclasses.asdict(HAPPOConfig()).items() if k != "member_init"}
    assert happo_config_from_json(old).member_init == "zero"  # a config.json written before the option


@given(st.integers(2, 8), st.floats(1.04, 1.5), SEEDS)
def test_a_mean_scaled_past_the_edge_plays_the_corner_itself(members, mean_scale, seed):
    """``mean_scale`` (HAPPOConfig): the bounded mean is mean_scale x tanh u, on the whole-batch path
    and on the wind's rows path (``members_mean``) alike. Members started on the corners then have
    means past the box's edge on their corner's signs, which the env's clip (DESIGN 12) makes the
    corner ``attack`` holds, exactly; at 1 the mean is tanh u, inside the box."""
    import adversary
    from config import with_member
    from hyperparameters import HAPPOConfig
    rng = np.random.default_rng(seed)
    obs = torch.as_tensor(with_member(rng.normal(0.0, 3.0, (4 * members, 19)), members), dtype=torch.float32)
    rows = np.arange(4 * members)
    played = {}
    for scale in (1.0, mean_scale):
        torch.manual_seed(seed)
        actor = population.make_actor(19 + members, 3, HAPPOConfig(members=members, member_init="corners",
                                                                   mean_scale=scale))
        whole = actor.sample(obs, deterministic=True)
        torch.testing.assert_close(actor.sample_rows(obs, rows, deterministic=True), whole, rtol=1e-6, atol=1e-6)
        played[scale] = whole
    torch.testing.assert_close(played[mean_scale], mean_scale * played[1.0], rtol=1e-6, atol=1e-6)
    signs = torch.tensor(np.array(list(adversary.CORNERS.values())), dtype=torch.float32)
    corners = signs[torch.arange(4 * members) % members % 8]
    assert bool((played[1.0].abs() < 1.0).all())
    assert torch.equal(played[mean_scale].clamp(-1.0, 1.0), corners)


@pytest.mark.parametrize("fields", [{"mean_scale": 0.0}, {"mean_scale": 1.1, "distribution": "beta"},
                                    {"mean_scale": 1.1, "bounded_mean": False}])
def test_mean_scale_needs_a_bounded_gaussian_and_a_positive_scale(fields):
    from hyperparameters import HAPPOConfig, happo_config_from_json
    with pytest.raises(ValueError, match="mean_scale scales a tanh-bounded Gaussian mean"):
        HAPPOConfig(**fields)
    old = {k: v for k, v in dataclasses.asdict(HAPPOConfig()).items() if k != "mean_scale"}
    assert happo_config_from_json(old).mean_scale == 1.0  # a config.json written before the option
