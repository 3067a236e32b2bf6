"""Tests of happo.py: Sec. 3.1, Appendix B and DESIGN 9 (HAPPO, Zhong et al. 2024, Alg. 1).

Layers: property tests of the pure functions against hand-written oracles (the clipped
surrogate, GAE as a forward sum, the clipped value loss); the HAPPO factor M read from inside
``happo_update`` against one computed from the updated actors; and a small learning test on a
one-step two-agent cooperative game. The networks (normalisers, actor set-up, state dicts)
are tested in test_networks.py.
"""

import copy

import numpy as np
import pytest
import torch
from hypothesis import example, given
from hypothesis import strategies as st

import happo

SMALL = happo.HAPPOConfig(hidden=(16, 16), epochs=2, num_minibatches=2)
SEEDS = st.integers(0, 2**32 - 1)


def make_batch(team, n, seed, critic_dim):
    """A hand-made batch: random obs, actions sampled from the actors, random adv/returns."""
    g = torch.Generator().manual_seed(seed)
    obs = {a: torch.randn(n, m.obs_norm.mean.numel(), generator=g) for a, m in team.actors.items()}
    act, logp = {}, {}
    for a, m in team.actors.items():
        act[a], logp[a] = m.act(obs[a])
    return dict(obs=obs, act=act, logp=logp, critic_obs=torch.randn(n, critic_dim, generator=g),
                adv=torch.randn(n, generator=g), ret=torch.randn(n, generator=g),
                v_old=torch.randn(n, generator=g))


def agent_order(seed, n_agents):
    """The order ``happo_update`` draws: its first use of the generator is randperm(n_agents)."""
    return torch.randperm(n_agents, generator=torch.Generator().manual_seed(seed)).tolist()


def seed_with_order(order):
    return next(s for s in range(100) if agent_order(s, len(order)) == order)


@pytest.fixture
def recorder(monkeypatch):
    """Record every ``ppo_clip_objective`` call (logp_old, factor) and every minibatch index."""
    calls, idxs = [], []
    objective, minibatches = happo.ppo_clip_objective, happo._minibatches

    def recording_objective(logp_new, logp_old, adv, clip, factor=None):
        calls.append((logp_old.detach().clone(), None if factor is None else factor.detach().clone()))
        return objective(logp_new, logp_old, adv, clip, factor)

    def recording_minibatches(n, num_minibatches, gen):
        chunks = minibatches(n, num_minibatches, gen)
        idxs.extend(chunks)
        return chunks

    monkeypatch.setattr(happo, "ppo_clip_objective", recording_objective)
    monkeypatch.setattr(happo, "_minibatches", recording_minibatches)
    return calls, idxs


def ratio(actor, batch, agent):
    """pi_new / pi_old of one agent on the whole batch, detached."""
    with torch.no_grad():
        return torch.exp(actor.log_prob(batch["obs"][agent], batch["act"][agent]) - batch["logp"][agent])


# --- HAPPO factor M (Zhong et al. 2024, Alg. 1) ------------------------------------------


@pytest.mark.parametrize("order", [["x", "y"], ["y", "x"]])
def test_factor_of_second_agent_is_ratio_of_first(recorder, order):
    """Zhong et al. 2024, Alg. 1 / DESIGN 9: agents go in a random order; M starts at 1 for the
    first agent and the second agent's surrogate is weighted by M = pi_new/pi_old of the first
    agent after its update (detached). Checked for both orders."""
    torch.set_num_threads(1)
    torch.manual_seed(0)
    calls, idxs = recorder
    team = happo.Team("A", {"x": (3, 1), "y": (2, 2)}, 5, SMALL)
    batch = make_batch(team, 64, seed=1, critic_dim=5)
    seed = seed_with_order([list(team.actors).index(a) for a in order])
    happo.happo_update(team, batch, torch.Generator().manual_seed(seed))
    per_agent = SMALL.epochs * SMALL.num_minibatches
    assert len(calls) == 2 * per_agent
    first, second = order
    expected = ratio(team.actors[first], batch, first)  # the first actor is not touched again
    assert (expected - 1).abs().max() > 1e-3  # the update moved the policy: M is not trivially 1
    for k, (logp_old, factor) in enumerate(calls):
        agent = first if k < per_agent else second
        idx = idxs[k]
        torch.testing.assert_close(logp_old, batch["logp"][agent][idx], rtol=0, atol=0)
        want = torch.ones(len(idx)) if agent == first else expected[idx]
        torch.testing.assert_close(factor, want, rtol=1e-6, atol=1e-7)


def test_factor_of_third_agent_is_product_of_ratios(recorder):
    """Zhong et al. 2024, Alg. 1: M is the running product over all agents updated before,
    M_3 = (pi_1new/pi_1old) (pi_2new/pi_2old), not only the last agent's ratio."""
    torch.set_num_threads(1)
    torch.manual_seed(0)
    calls, idxs = recorder
    team = happo.Team("A", {"x": (3, 1), "y": (2, 2), "z": (4, 1)}, 5, SMALL)
    batch = make_batch(team, 64, seed=2, critic_dim=5)
    seed = 0
    order = [list(team.actors)[i] for i in agent_order(seed, 3)]
    happo.happo_update(team, batch, torch.Generator().manual_seed(seed))
    per_agent = SMALL.epochs * SMALL.num_minibatches
    r1, r2 = (ratio(team.actors[a], batch, a) for a in order[:2])
    assert (r1 - 1).abs().max() > 1e-3 and (r2 - 1).abs().max() > 1e-3
    for k in range(2 * per_agent, 3 * per_agent):
        torch.testing.assert_close(calls[k][1], (r1 * r2)[idxs[k]], rtol=1e-6, atol=1e-7)


def test_frozen_agent_gives_no_factor(recorder):
    """DESIGN 9 / curriculum stage 0: an agent that does not learn has pi_new = pi_old, so the
    learning agent's M is 1 and its parameters, and only its, change."""
    torch.manual_seed(0)
    calls, _ = recorder
    team = happo.Team("A", {"x": (3, 1), "y": (2, 2)}, 5, SMALL)
    frozen = copy.deepcopy(team.actors["y"].state_dict())
    happo.happo_update(team, make_batch(team, 32, seed=3, critic_dim=5), torch.Generator(), trainable={"x"})
    assert all(torch.equal(f, torch.ones_like(f)) for _, f in calls)
    assert len(calls) == SMALL.epochs * SMALL.num_minibatches
    for k, v in team.actors["y"].state_dict().items():
        assert torch.equal(v, frozen[k])


# --- Clipped surrogate (PPO; HAPPO with one agent, Team B) -------------------------------


def clipped_surrogate(r, adv, clip):
    """Hand-written PPO objective per sample: min(r A, clip(r, 1-eps, 1+eps) A)."""
    return np.minimum(r * adv, np.clip(r, 1 - clip, 1 + clip) * adv)


SAMPLES = st.lists(st.tuples(st.floats(0.2, 3.0), st.floats(-5.0, 5.0), st.floats(0.1, 4.0)),
                   min_size=1, max_size=40)


@given(SAMPLES, st.floats(0.05, 0.5), SEEDS)
@example([(1.5, 2.0, 1.0), (0.5, -2.0, 1.0)], 0.2, 0)  # both clipped regions
@example([(1.5, -2.0, 1.0), (0.5, 2.0, 1.0)], 0.2, 0)  # both pessimistic unclipped regions
def test_objective_is_ppo_clip(samples, clip, seed):
    """Schulman et al. 2017 eq. 7 (HAPPO with a single agent, M = 1): the objective is
    mean(min(r A, clip(r) A)) whether factor is None or ones; with M > 0 it is
    mean(M min(r A, clip(r) A)) (the HAPPO surrogate of Zhong et al. 2024, Alg. 1)."""
    r, adv, m = (np.array(c, dtype=np.float64) for c in zip(*samples))
    logp_old = np.random.default_rng(seed).uniform(-3.0, 3.0, r.shape)
    args = [torch.tensor(x, dtype=torch.float32) for x in (logp_old + np.log(r), logp_old, adv)]
    plain = happo.ppo_clip_objective(*args, clip)
    ones = happo.ppo_clip_objective(*args, clip, torch.ones(len(r)))
    weighted = happo.ppo_clip_objective(*args, clip, torch.tensor(m, dtype=torch.float32))
    assert float(plain) == pytest.approx(clipped_surrogate(r, adv, clip).mean(), rel=1e-4, abs=1e-4)
    assert float(ones) == float(plain)
    assert float(weighted) == pytest.approx((m * clipped_surrogate(r, adv, clip)).mean(), rel=1e-4, abs=1e-4)


@pytest.mark.parametrize("r, adv, value, grad", [
    (1.5, 2.0, 1.2 * 2.0, 0.0),  # r > 1+eps, A > 0: clipped, no gradient
    (0.5, -2.0, 0.8 * -2.0, 0.0),  # r < 1-eps, A < 0: clipped, no gradient
    (1.5, -2.0, -3.0, -3.0),  # r > 1+eps, A < 0: unclipped (pessimistic), d/dlogp = r A
    (0.5, 2.0, 1.0, 1.0),  # r < 1-eps, A > 0: unclipped
    (1.1, 2.0, 2.2, 2.2),  # inside the trust region
])
def test_objective_regions_and_gradient(r, adv, value, grad):
    """Schulman et al. 2017, Fig. 1: the clipped regions are flat (zero gradient), elsewhere
    the objective is r A with gradient r A with respect to log pi (eps = 0.2)."""
    logp_new = torch.tensor([np.log(r)], requires_grad=True)
    obj = happo.ppo_clip_objective(logp_new, torch.zeros(1), torch.tensor([adv]), 0.2)
    obj.backward()
    assert float(obj.detach()) == pytest.approx(value, rel=1e-5)
    assert float(logp_new.grad) == pytest.approx(grad, rel=1e-5, abs=1e-7)


def test_single_agent_update_is_plain_ppo(recorder):
    """Sec. 3.1 / DESIGN 9: Team B has one agent, so HAPPO is plain PPO: M = 1 and the actor
    ends where a hand-written PPO loop (normalised adv, clipped surrogate, entropy bonus,
    grad-norm clip, Adam) on the same minibatches takes it."""
    torch.set_num_threads(1)
    torch.manual_seed(0)
    calls, idxs = recorder
    team = happo.Team("B", {"wind": (4, 3)}, 4, SMALL)
    batch = make_batch(team, 48, seed=4, critic_dim=4)
    actor = copy.deepcopy(team.actors["wind"])
    opt = torch.optim.Adam(actor.parameters(), lr=SMALL.actor_lr, eps=1e-5)
    happo.happo_update(team, batch, torch.Generator().manual_seed(0))
    assert all(torch.equal(f, torch.ones_like(f)) for _, f in calls)
    adv = (batch["adv"] - batch["adv"].mean()) / (batch["adv"].std() + 1e-8)
    obs, act, logp_old = batch["obs"]["wind"], batch["act"]["wind"], batch["logp"]["wind"]
    for idx in idxs[:len(calls)]:
        d = actor.dist(obs[idx])
        r = torch.exp(d.log_prob(act[idx]).sum(-1) - logp_old[idx])
        surr = torch.min(r * adv[idx], torch.clamp(r, 1 - SMALL.clip, 1 + SMALL.clip) * adv[idx]).mean()
        opt.zero_grad()
        (-(surr + SMALL.entropy_coef * d.entropy().sum(-1).mean())).backward()
        torch.nn.utils.clip_grad_norm_(actor.parameters(), SMALL.max_grad_norm)
        opt.step()
    for k, v in actor.state_dict().items():
        torch.testing.assert_close(team.actors["wind"].state_dict()[k], v, rtol=1e-5, atol=1e-6)


# --- GAE (Schulman et al. 2016; Appendix B gamma, lambda) --------------------------------


def gae_forward_sum(rewards, values, next_values, dones, gamma, lam):
    """Plain per-env loop: A_t = sum_l (gamma lam)^l delta_{t+l}, stopping after the first end."""
    T, N = rewards.shape
    adv = np.zeros((T, N))
    for n in range(N):
        for t in range(T):
            for k in range(t, T):
                delta = rewards[k, n] + gamma * next_values[k, n] - values[k, n]
                adv[t, n] += (gamma * lam) ** (k - t) * delta
                if dones[k, n]:
                    break
    return adv, adv + values


@given(st.integers(1, 12), st.integers(1, 4), st.floats(0.0, 1.0), st.floats(0.0, 1.0), SEEDS)
def test_gae_matches_per_env_loop(T, N, gamma, lam, seed):
    """Schulman et al. 2016 eq. 16 with episode ends: the batched backward recursion equals
    the forward sum per env; a truncation (done, next value V(final obs)) is bootstrapped, a
    termination (done, next value 0) is not, and neither leaks across the episode end."""
    rng = np.random.default_rng(seed)
    rewards, values = rng.normal(size=(T, N)), rng.normal(size=(T, N))
    dones = rng.random((T, N)) < 0.3
    truncated = dones & (rng.random((T, N)) < 0.5)
    next_values = np.zeros((T, N))
    next_values[:-1] = values[1:]  # V(s_{t+1}) inside an episode
    next_values[-1] = rng.normal(size=N)  # rollout end: bootstrap
    next_values[dones] = 0.0  # termination
    next_values[truncated] = rng.normal(size=truncated.sum())  # time-out: V(final obs)
    adv, ret = happo.gae(rewards, values, next_values, dones.astype(np.float64), gamma, lam)
    want_adv, want_ret = gae_forward_sum(rewards, values, next_values, dones, gamma, lam)
    np.testing.assert_allclose(adv, want_adv, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(ret, want_ret, rtol=1e-9, atol=1e-9)


def test_gae_hand_computed():
    """Appendix B GAE on T=3, N=1, gamma=0.9, lam=0.8: step 0 inside the episode, step 1 a
    time-out (bootstrapped from V(final obs) = 2), step 2 a termination (next value 0).
    deltas: 1 + 0.9*1 - 0.5 = 1.4; 2 + 0.9*2 - 1 = 2.8; 3 - 1.5 = 1.5;
    A = [1.4 + 0.72*2.8, 2.8, 1.5] = [3.416, 2.8, 1.5]; returns A + V = [3.916, 3.8, 3.0]."""
    rewards, values = np.array([[1.0], [2.0], [3.0]]), np.array([[0.5], [1.0], [1.5]])
    next_values, dones = np.array([[1.0], [2.0], [0.0]]), np.array([[0.0], [1.0], [1.0]])
    adv, ret = happo.gae(rewards, values, next_values, dones, 0.9, 0.8)
    np.testing.assert_allclose(adv[:, 0], [3.416, 2.8, 1.5], rtol=1e-12)
    np.testing.assert_allclose(ret[:, 0], [3.916, 3.8, 3.0], rtol=1e-12)


# --- Running normalisers (Appendix B: value and feature normalisation) ------------------

@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3), st.floats(0.05, 0.5))
@example(0.0, 1.0, 0.5, 0.2)  # moved past the clip, towards the target: the clipped error counts
def test_value_loss_is_the_max_of_plain_and_clipped_errors(v_old, v_new, target, clip):
    """MAPPO's clipped value loss: max((v - R)^2, (v_old + clip(v - v_old, +-eps) - R)^2)."""
    v_clipped = v_old + min(max(v_new - v_old, -clip), clip)
    want = max((v_new - target) ** 2, (v_clipped - target) ** 2)
    got = happo.value_loss(torch.tensor([v_new]), torch.tensor([v_old]), torch.tensor([target]), clip)
    assert float(got) == pytest.approx(want, rel=1e-5, abs=1e-6)
    if abs(v_new - v_old) <= clip:
        assert float(got) == pytest.approx((v_new - target) ** 2, rel=1e-5, abs=1e-6)


# --- Actor (Appendix B / DESIGN 9: orthogonal init, state-independent log-std) -----------


# t_i(o) = W_i . o with |W_i|^2 = 0.3125: targets mostly inside the action box [-1, 1] (tanh mean)
W_TARGET = 0.5 * torch.tensor([[1.0, -0.5, 0.0], [0.0, 0.5, -1.0]])


def toy_batch(team, gen, n):
    """One-step cooperative game: o ~ N(0, I_3) seen by both agents, team reward
    r = -(a_x - t_x(o))^2 - (a_y - t_y(o))^2; one-step GAE (done = 1, next value 0)."""
    o = torch.randn(n, 3, generator=gen)  # (B, 3)
    critic_obs = torch.cat([o, o], 1)  # (B, 6): HARL-A team critic on the concatenated obs
    for actor in team.actors.values():  # the trainer's order: norms first, then act
        actor.obs_norm.update(o)
    team.critic.obs_norm.update(critic_obs)
    act, logp = {}, {}
    for a, actor in team.actors.items():
        act[a], logp[a] = actor.act(o)
    target = o @ W_TARGET.T  # (B, 2)
    reward = -((act["x"][:, 0] - target[:, 0]) ** 2) - (act["y"][:, 0] - target[:, 1]) ** 2
    v = team.critic.value(critic_obs)
    ones = np.ones((1, n))
    adv, ret = happo.gae(reward.numpy()[None], v.numpy()[None], 0 * ones, ones, team.cfg.gamma, team.cfg.lam)
    batch = dict(obs={"x": o, "y": o}, act=act, logp=logp, critic_obs=critic_obs,
                 adv=torch.as_tensor(adv[0], dtype=torch.float32),
                 ret=torch.as_tensor(ret[0], dtype=torch.float32), v_old=v)
    return batch, float(reward.mean())


def test_happo_learns_cooperative_toy_task():
    """Zhong et al. 2024 (monotonic improvement) / Sec. 3.1: sequential updates raise the team
    return. Initially E[r] = -(|W_x|^2 + |W_y|^2 + 2 sigma0^2) = -(0.625 + 2 e^-1) = -1.36.
    An agent that ignores o has a mean-action error E[(mu_i - t_i)^2] >= |W_i|^2 = 0.3125,
    so an error below a tenth of that shows that each agent learned its own target (the
    sampled return is then bounded by the policies' remaining variance)."""
    torch.set_num_threads(1)
    torch.manual_seed(0)
    team = happo.Team("A", {"x": (3, 1), "y": (3, 1)}, 6, happo.HAPPOConfig(hidden=(64, 64)))
    gen = torch.Generator().manual_seed(0)
    _, start = toy_batch(team, gen, 4096)
    assert start == pytest.approx(-0.625 - 2 * np.exp(-1.0), abs=0.1)
    for _ in range(30):
        batch, _ = toy_batch(team, gen, 1024)
        happo.happo_update(team, batch, gen)
    _, end = toy_batch(team, gen, 4096)
    assert end > start + 0.5, f"mean reward {start:.3f} -> {end:.3f}"
    o = torch.randn(4096, 3, generator=gen)
    target = o @ W_TARGET.T  # (B, 2)
    for i, agent in enumerate(("x", "y")):
        mu = team.actors[agent].act(o, deterministic=True)[0][:, 0]
        error = float(((mu - target[:, i]) ** 2).mean())
        assert error < 0.1 * float(W_TARGET[i].square().sum()), f"agent {agent}: mean-action error {error:.4f}"
