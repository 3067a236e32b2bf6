"""Sec. 3.1 and Appendix B: HAPPO with team-separated critics (HARL-A), in torch.

Zhong et al. (2024) update a team's agents one after another in a fresh random order; each
agent's clipped surrogate is weighted by the factor M, the product of the probability ratios
of the agents updated before it in this round. Peterson et al. (2025, HARL-A) give each team
its own critic: Team A (drone + arm) is judged on the 60-D concatenation of their
observations, Team B (the wind) on its 19-D observation; each team's advantages come from
its own critic and reward. Team B has one agent, so its update is plain PPO.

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

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn


STD_PARAMS = ("exp", "sigmoid")
SIGMOID_STD_MAX, SIGMOID_STD_P0 = 0.5, 1.0  # PKU HARL's DiagGaussian: std_y_coef 0.5, std_x_coef 1


@dataclass(frozen=True)
class HAPPOConfig:
    """Appendix B, Table 3: HAPPO hyperparameters (and the kit's implementation details)."""

    hidden: tuple = (128, 128)  # actor and critic hidden layers
    actor_lr: float = 5e-4
    critic_lr: float = 5e-4
    gamma: float = 0.99
    lam: float = 0.95  # GAE lambda
    clip: float = 0.2  # PPO clip range
    epochs: int = 5  # PPO epochs
    entropy_coef: float = 0.006
    max_grad_norm: float = 10.0
    value_norm: bool = True
    feature_norm: bool = True
    # Implementation detail: the paper does not give these. Two minibatches per epoch (one
    # was measured no faster: 661 vs 671 ms per stage-3 update, bench/bench_train.py), and
    # an initial std of ~0.6 does not flip the drone.
    num_minibatches: int = 2
    init_log_std: float = -0.5
    # Implementation detail: the Gaussian's mean is tanh of the MLP's output, so it stays in
    # the action box [-1, 1] that the env clips to. With an unbounded mean, the mean drifted
    # far outside the box (median |yaw-rate mean| 4.9 after stage 0, roll and pitch saturated
    # half of the time), where the env no longer feels it and nothing pulls it back; the
    # drone then flew bang-bang on its body rates and flipped.
    bounded_mean: bool = True
    # An option, off by default: clamp the log-std to at most this (None: unbounded). With
    # actions clipped to [-1, 1], a wider Gaussian only saturates the actions more, and the
    # entropy bonus grows the std of the agents whose noise the reward hardly sees: in the
    # committed 20 M-step run the wind's std rose from 0.6 to about 5 and the arm's from 0.5
    # to 0.8 in stage 3, and the arm's noise cost 8 points of stage-3 success. A cap of -0.5
    # (the initial value) also makes the wind a sharper adversary; its effect on a whole run
    # is in RESULTS.md, and whether to make it the default is open.
    max_log_std: float = None
    # An option, "exp" by default: how the state-independent parameter p gives the std.
    # "exp": std = exp(p), p starting at init_log_std. "sigmoid": PKU HARL's DiagGaussian,
    # std = SIGMOID_STD_MAX sigmoid(p), p starting at 1 (std 0.37), so the std can never pass
    # 0.5 however the entropy bonus pushes it.
    std_param: str = "exp"
    value_loss_coef: float = 1.0  # clipped value loss (MAPPO style), on normalised returns

    def __post_init__(self):
        if self.std_param not in STD_PARAMS:
            raise ValueError(f"std_param must be one of {', '.join(STD_PARAMS)}; got {self.std_param!r}.")
        if self.std_param == "sigmoid" and self.max_log_std is not None:
            raise ValueError("max_log_std caps std = exp(p) only; std_param 'sigmoid' is bounded by itself.")


def config_from_json(d):
    """A HAPPOConfig from its config.json dict (lists back to tuples). A config written before
    ``bounded_mean`` existed had unbounded means, so a missing entry reads as False."""
    d = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
    d.setdefault("bounded_mean", False)
    d.setdefault("max_log_std", None)  # likewise: older runs had no cap on the log-std
    d.setdefault("std_param", "exp")  # and every older run had std = exp(p)
    return HAPPOConfig(**d)


def load_fitting(load, path):
    """Call ``load()`` (a load_state_dict of what ``path`` holds); a checkpoint whose keys or
    shapes do not fit this version's networks becomes a ValueError a user can act on."""
    try:
        load()
    except (RuntimeError, KeyError) as e:
        raise ValueError(f"{path} does not fit this version's networks (was it written by an older version "
                         f"of the kit?): {str(e).splitlines()[0]}") from None


class RunningNorm(nn.Module):
    """Running mean / variance (parallel-batch Welford), kept as buffers so they are saved.

    Used twice (Appendix B): feature normalisation of the inputs of every network, and
    value normalisation of each critic's return targets.
    """

    def __init__(self, dim, eps=1e-5, clip=10.0):
        super().__init__()
        self.register_buffer("mean", torch.zeros(dim, dtype=torch.float64))
        self.register_buffer("var", torch.ones(dim, dtype=torch.float64))
        self.register_buffer("count", torch.tensor(eps, dtype=torch.float64))
        self.eps, self.clip = eps, clip
        self._f32 = None  # (mean, std) as float32, made from the buffers when first needed

    @torch.no_grad()
    def update(self, x):
        x = x.reshape(-1, self.mean.numel()).double()
        n, mean, var = x.shape[0], x.mean(0), x.var(0, unbiased=False)
        delta, total = mean - self.mean, self.count + n
        self.mean += delta * n / total
        self.var.copy_((self.var * self.count + var * n + delta**2 * self.count * n / total) / total)
        self.count.copy_(total)
        self._f32 = None

    def _load_from_state_dict(self, *args, **kwargs):
        super()._load_from_state_dict(*args, **kwargs)
        self._f32 = None

    def stats32(self):
        """(mean, sqrt(var + eps)) as float32: converted once per change of the statistics, not
        at every call (a rollout normalises every step, an update every minibatch)."""
        if self._f32 is None:
            with torch.inference_mode(False):  # ordinary tensors, even when first asked for in a rollout
                self._f32 = (self.mean.float(), torch.sqrt(self.var.float() + self.eps))
        return self._f32

    def normalize(self, x):
        mean, std = self.stats32()
        z = (x - mean) / std
        return z.clamp(-self.clip, self.clip) if self.clip else z

    def denormalize(self, z):
        mean, std = self.stats32()
        return z * std + mean


def mlp(in_dim, hidden, out_dim, out_gain):
    """[128, 128] ReLU MLP with orthogonal init: hidden gain sqrt(2), head gain ``out_gain``."""
    layers, last = [], in_dim
    for h in hidden:
        lin = nn.Linear(last, h)
        nn.init.orthogonal_(lin.weight, np.sqrt(2))
        nn.init.zeros_(lin.bias)
        layers += [lin, nn.ReLU()]
        last = h
    head = nn.Linear(last, out_dim)
    nn.init.orthogonal_(head.weight, out_gain)
    nn.init.zeros_(head.bias)
    return nn.Sequential(*layers, head)


def run_mlp(net, x):
    """``net(x)`` for an ``mlp``, calling its layers' functions directly: the same arithmetic
    without a module call per layer, which costs more than a small layer's matmul."""
    for layer in net:
        x = nn.functional.linear(x, layer.weight, layer.bias) if isinstance(layer, nn.Linear) else torch.relu(x)
    return x


class Actor(nn.Module):
    """One agent's policy (no parameter sharing): diagonal Gaussian, state-independent log-std."""

    def __init__(self, obs_dim, act_dim, cfg):
        super().__init__()
        self.obs_norm = RunningNorm(obs_dim, clip=10.0 if cfg.feature_norm else 0.0)
        self.feature_norm = cfg.feature_norm
        self.bounded_mean = cfg.bounded_mean
        self.mean_net = mlp(obs_dim, cfg.hidden, act_dim, out_gain=0.01)
        self.std_param = cfg.std_param
        p0 = cfg.init_log_std if cfg.std_param == "exp" else SIGMOID_STD_P0
        self.log_std = nn.Parameter(torch.full((act_dim,), p0))  # p: the log-std for "exp"
        self.max_log_std = cfg.max_log_std

    def inputs(self, obs):
        """The network's input for raw observations: normalised (Appendix B), or as they are."""
        return self.obs_norm.normalize(obs) if self.feature_norm else obs

    def mean(self, obs, normalized=False):
        """The Gaussian's mean, (B, act), for raw observations (or ``inputs(obs)`` already)."""
        m = run_mlp(self.mean_net, obs if normalized else self.inputs(obs))
        return torch.tanh(m) if self.bounded_mean else m

    def std_log(self):
        """The log-std in force, (act,): for "exp" the parameter, clamped to ``max_log_std`` if
        set; for "sigmoid" the log of ``std()``."""
        if self.std_param == "sigmoid":
            return torch.log(self.std())
        return self.log_std if self.max_log_std is None else self.log_std.clamp(max=self.max_log_std)

    def std(self):
        """The std in force, (act,): exp(std_log()), or SIGMOID_STD_MAX sigmoid(p)."""
        if self.std_param == "sigmoid":
            return SIGMOID_STD_MAX * torch.sigmoid(self.log_std)
        return self.std_log().exp()

    def dist(self, obs, normalized=False):
        # validate_args=False: the mean and std are finite by construction, and the checks
        # cost a pass over the batch every minibatch (same numbers either way)
        return torch.distributions.Normal(self.mean(obs, normalized), self.std(), validate_args=False)

    def log_prob(self, obs, act, normalized=False):
        """Joint log-probability of the action vector (sum over its dimensions), (B,)."""
        return self.dist(obs, normalized).log_prob(act).sum(-1)

    @torch.inference_mode()
    def sample(self, obs, deterministic=False):
        """An action for each row of ``obs``, (B, act): a draw of the policy, or its mean.

        The draw is mean + std * noise with the same noise ``act`` draws, without the
        log-probability (a rollout computes those afterwards, in one pass, ``Actor.log_prob``).
        """
        mean = self.mean(obs)
        if deterministic:
            return mean
        return mean + self.std() * torch.randn_like(mean)

    @torch.no_grad()
    def act(self, obs, deterministic=False):
        """A sample of the policy (or its mean) and its log-probability, from the same noise:
        mean + std * noise, log N(noise) - log std (``sample`` draws the action alone)."""
        mean = self.mean(obs)
        noise = torch.zeros_like(mean) if deterministic else torch.randn_like(mean)
        log_std = self.std_log()
        a = mean + self.std() * noise
        logp = (-0.5 * noise**2 - log_std - 0.5 * np.log(2 * np.pi)).sum(-1)
        return a, logp


class Critic(nn.Module):
    """A team's value function; predicts normalised returns, ``value`` gives return units."""

    def __init__(self, obs_dim, cfg):
        super().__init__()
        self.obs_norm = RunningNorm(obs_dim, clip=10.0 if cfg.feature_norm else 0.0)
        self.value_norm = RunningNorm(1, clip=0.0)
        self.cfg = cfg
        self.net = mlp(obs_dim, cfg.hidden, 1, out_gain=1.0)

    def inputs(self, obs):
        """The network's input for raw observations: normalised (Appendix B), or as they are."""
        return self.obs_norm.normalize(obs) if self.cfg.feature_norm else obs

    def forward(self, obs, normalized=False):
        """Normalised value prediction, (B,), for raw observations (or ``inputs(obs)``)."""
        return run_mlp(self.net, obs if normalized else self.inputs(obs)).squeeze(-1)

    @torch.no_grad()
    def value(self, obs):
        v = self(obs)
        return self.value_norm.denormalize(v.unsqueeze(-1)).squeeze(-1) if self.cfg.value_norm else v


def gae(rewards, values, next_values, dones, gamma, lam, steps=None):
    """Generalised advantage estimation over a (T, N) rollout (Appendix B: gamma, lambda).

    ``next_values[t]`` is the value of the state after step t: V(s_{t+1}) inside an episode,
    V(final observation) at a time-out that is bootstrapped (a truncation), 0 at a termination
    (and at a time-out that is terminal: ``train.bootstraps_time_outs``).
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
        self.actors = {a: Actor(o, d, cfg) for a, (o, d) in agents.items()}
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
        finished run's policy-only checkpoint does not: ``runs.policy_only``)."""
        for k, m in self.modules().items():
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
                _step(opt, actor.parameters(), -(surr + cfg.entropy_coef * entropy), cfg.max_grad_norm)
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
