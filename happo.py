"""Sec. 3.1 and Appendix B: HAPPO with team-separated critics (HARL-A), in torch.

Zhong et al. (2024) update a team's agents one after another in a fresh random order; each
agent's clipped surrogate is weighted by the factor M, the product of the probability ratios
of the agents updated before it in this round. Peterson et al. (2025, HARL-A) give each team
its own critic: Team A (drone + arm) is judged on the 60-D concatenation of their
observations, Team B (the wind) on its 19-D observation; each team's advantages come from
its own critic and reward. Team B has one agent, the wind, so its update is PPO (no factor
M); in HARL-AC that agent is a population of wind actors (``population.PopulationActor``), whose
loss adds the crowding penalty on members whose means come close (``HAPPOConfig.crowding_coef``).

| symbol                  | code name                  | units / shape |
|-------------------------|----------------------------|---------------|
| pi_i(a | o)             | ``Actor`` (diagonal Gaussian) | -          |
| V_A(s), V_B(s)          | ``Critic``                 | return units  |
| gamma, lambda           | ``gamma``, ``lam``         | -             |
| A_t (GAE)               | ``adv`` (T, N)             | return units  |
| r_t(theta) = pi/pi_old  | ``ratio``                  | -             |
| M (HAPPO factor)        | ``factor`` (B,)            | -             |
| epsilon (clip)          | ``clip``                   | -             |
"""

import numpy as np
import torch
from torch import nn

from hyperparameters import HAPPOConfig  # noqa: F401  (Appendix B's settings, torch-free; as happo.HAPPOConfig)
from networks import Critic
from population import make_actor


def load_fitting(load, path):
    """Call ``load()`` (a load_state_dict of what ``path`` holds); a checkpoint whose keys or
    shapes do not fit this version's networks becomes a ValueError a user can act on."""
    try:
        load()
    except (RuntimeError, KeyError) as e:
        raise ValueError(f"{path} does not fit this version's networks (was it written by an older version "
                         f"of the kit?): {str(e).splitlines()[0]}") from None


def gae(rewards, values, next_values, dones, gamma, lam, steps=None):
    """Generalised advantage estimation over a (T, N) rollout (Appendix B: gamma, lambda).

    ``next_values[t]`` is the value of the state after step t: V(s_{t+1}) inside an episode,
    V(final observation) at a time-out that is bootstrapped (a truncation), 0 at a termination
    (and at a time-out that is terminal: ``trainer.bootstraps_time_outs``).
    ``dones[t]`` cuts the recursion at any episode end. ``steps`` ((T, N) bool, optional): the
    agent's own steps (its decisions, ``decisions.py``); the recursion passes over the others.
    Returns (advantages, returns).
    """
    T = rewards.shape[0]
    adv = np.zeros_like(rewards)
    last = np.zeros_like(rewards[0])
    for t in reversed(range(T)):
        delta = rewards[t] + gamma * next_values[t] - values[t]
        new = delta + gamma * lam * (1.0 - dones[t]) * last
        last = new if steps is None else np.where(steps[t], new, last)
        adv[t] = last
    return adv, adv + values


def ppo_clip_objective(logp_new, logp_old, adv, clip, factor=None):
    """Clipped surrogate min(r A, clip(r) A), weighted per sample by the HAPPO factor M."""
    ratio = torch.exp(logp_new - logp_old)
    surr = torch.min(ratio * adv, torch.clamp(ratio, 1 - clip, 1 + clip) * adv)
    return (surr if factor is None else factor * surr).mean()


def value_loss(v_new, v_old, target, clip):
    """Clipped value loss (MAPPO style) on normalised values: max of plain and clipped MSE."""
    v_clipped = v_old + torch.clamp(v_new - v_old, -clip, clip)
    return torch.max((v_new - target) ** 2, (v_clipped - target) ** 2).mean()


def adam(module, lr):
    """Adam over a module's parameters (eps 1e-5), stepping all of them with torch's foreach
    kernels: the same numbers as one tensor at a time, in fewer calls."""
    return torch.optim.Adam(module.parameters(), lr=lr, eps=1e-5, foreach=True)


class Team:
    """A team's agents (actors), its critic and their optimisers."""

    def __init__(self, name, agents, critic_dim, cfg):
        """``agents``: dict agent name -> (obs_dim, act_dim)."""
        self.name, self.cfg = name, cfg
        self.actors = {a: make_actor(o, d, cfg) for a, (o, d) in agents.items()}
        self.critic = Critic(critic_dim, cfg)
        self.actor_opts = {a: adam(m, cfg.actor_lr)
                           for a, m in self.actors.items()}
        self.critic_opt = adam(self.critic, cfg.critic_lr)

    def modules(self):
        return {**{f"actor_{a}": m for a, m in self.actors.items()}, "critic": self.critic}

    def state_dict(self):
        out = {k: m.state_dict() for k, m in self.modules().items()}
        out.update({f"opt_{a}": o.state_dict() for a, o in self.actor_opts.items()})
        out["opt_critic"] = self.critic_opt.state_dict()
        return out

    def load_state_dict(self, state):
        """Load the networks, and the optimisers' states where ``state`` holds them (a
        finished run's policy-only checkpoint does not: ``runs.policy_only``), and the critic
        where it does (a stage-3 snapshot holds the actors alone: ``runs.actors_only``)."""
        for k, m in self.modules().items():
            if k != "critic" or "critic" in state:
                m.load_state_dict(state[k])
        for a, o in self.actor_opts.items():
            if f"opt_{a}" in state:
                o.load_state_dict(state[f"opt_{a}"])
        if "opt_critic" in state:
            self.critic_opt.load_state_dict(state["opt_critic"])


def _minibatches(n, num_minibatches, gen):
    perm = torch.randperm(n, generator=gen)
    return torch.chunk(perm, num_minibatches)


def _step(opt, params, loss, max_grad_norm):
    opt.zero_grad()
    loss.backward()
    nn.utils.clip_grad_norm_(params, max_grad_norm)
    opt.step()


def happo_update(team, batch, gen, trainable=None):
    """One HAPPO update of a team (Zhong et al. 2024, Alg. 1; HARL-A team critic).

    ``batch``: dict with ``obs`` (agent -> (B, obs)), ``act`` (agent -> (B, act)),
    ``logp`` (agent -> (B,)), ``critic_obs`` (B, c), ``adv`` (B,), ``ret`` (B,) in return
    units, ``v_old`` (B,) in return units. ``trainable``: the agents that learn (stage 0
    freezes the arm); ``gen`` a torch.Generator for the agent order and the minibatches.
    Returns a dict of losses for logging.
    """
    cfg = team.cfg
    agents = list(team.actors) if trainable is None else [a for a in team.actors if a in trainable]
    adv = batch["adv"]
    adv = (adv - adv.mean()) / (adv.std() + 1e-8)  # Implementation detail: per-team adv norm
    n = adv.shape[0]
    factor = torch.ones(n)
    logs = {}
    order = [agents[i] for i in torch.randperm(len(agents), generator=gen).tolist()]
    for agent in order:
        actor, opt = team.actors[agent], team.actor_opts[agent]
        obs, act, logp_old = batch["obs"][agent], batch["act"][agent], batch["logp"][agent]
        obs = actor.inputs(obs)  # normalised once: the statistics do not change in the update
        for _ in range(cfg.epochs):
            for idx in _minibatches(n, cfg.num_minibatches, gen):
                d = actor.dist(obs[idx], normalized=True)
                logp = d.log_prob(act[idx]).sum(-1)
                surr = ppo_clip_objective(logp, logp_old[idx], adv[idx], cfg.clip, factor[idx])
                entropy = d.entropy().sum(-1).mean()
                loss = -(surr + cfg.entropy_coef * entropy)
                if cfg.mean_penalty:
                    loss = loss + cfg.mean_penalty * actor.mean_excess(obs[idx], normalized=True).sum(-1).mean()
                if cfg.crowding_coef:
                    loss = loss + cfg.crowding_coef * d.crowding(cfg.member_gap).mean()
                _step(opt, actor.parameters(), loss, cfg.max_grad_norm)
        with torch.no_grad():
            logp_new = actor.log_prob(obs, act, normalized=True)
            factor = factor * torch.exp(logp_new - logp_old)  # M <- M * pi_new / pi_old
        logs[f"{agent}_policy_loss"] = -float(surr.detach())
        logs[f"{agent}_entropy"] = float(entropy.detach())
        logs[f"{agent}_approx_kl"] = float((logp_old - logp_new).mean())
    critic = team.critic
    with torch.no_grad():
        if cfg.value_norm:
            # the old predictions in the critic's own (pre-update) normalised units, so that
            # the value clip is centred on what the critic output; then the new statistics
            v_old = critic.value_norm.normalize(batch["v_old"].unsqueeze(-1)).squeeze(-1)
            critic.value_norm.update(batch["ret"].unsqueeze(-1))
            target = critic.value_norm.normalize(batch["ret"].unsqueeze(-1)).squeeze(-1)
        else:
            target, v_old = batch["ret"], batch["v_old"]
    critic_in = critic.inputs(batch["critic_obs"])
    for _ in range(cfg.epochs):
        for idx in _minibatches(n, cfg.num_minibatches, gen):
            loss = cfg.value_loss_coef * value_loss(critic(critic_in[idx], normalized=True), v_old[idx], target[idx],
                                                    cfg.clip)
            _step(team.critic_opt, critic.parameters(), loss, cfg.max_grad_norm)
    logs["value_loss"] = float(loss.detach())
    return logs
