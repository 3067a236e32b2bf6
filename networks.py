"""Appendix B: the networks of HAPPO, in torch: every actor (one per agent, no parameter
sharing), the team critics, and the running normalisers of their inputs and of the returns.

Each actor is a policy over its agent's action box [-1, 1]^d: a diagonal Gaussian
(``Actor``: the paper's, with a state-independent std), a Beta distribution per axis
(``BetaActor``: an option for the wind agent, whose support is the box itself), or a population
of either (``population.PopulationActor``: an option, several wind agents). All give the same interface to
the rollout and to the HAPPO update: ``inputs``, ``obs_norm``, ``sample``, ``mean``, ``dist`` (an
object with per-axis ``log_prob`` and ``entropy``) and ``log_prob``.

| symbol                         | code name                  | shape    |
|--------------------------------|----------------------------|----------|
| pi_i(a | o), Gaussian          | ``Actor``                  | (B, act) |
| pi_i(a | o), Beta on [-1, 1]   | ``BetaActor``              | (B, act) |
| alpha, beta (Beta's shapes)    | ``BetaActor.shapes``       | (B, act) |
| K adversaries, one per row     | ``population.PopulationActor`` | (B, act) |
| V_A(s), V_B(s)                 | ``Critic``                 | (B,)     |
| running mean / variance        | ``RunningNorm``            | (dim,)   |
"""


import numpy as np
import torch
from torch import nn


SIGMOID_STD_MAX, SIGMOID_STD_P0 = 0.5, 1.0  # PKU HARL's DiagGaussian: std_y_coef 0.5, std_x_coef 1
MEAN_BOUND = 2.0  # tanh(2) = 0.964: where ``Actor.mean_excess`` begins; tanh' is 0.07 there, not 0
BETA_EDGE = 1e-6  # a Beta draw is kept this far inside [0, 1] when its log-probability is taken
# Implementation detail: a matrix product of 1-3 rows takes another of MKL's kernels, whose last
# bits differ from those of the same rows in a larger batch; from 4 rows on, each row's result is
# the larger batch's bit for bit (measured on this kit's CPUs). ``on_rows`` pads to this many.
MIN_ROWS = 4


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


def padded_index(rows):
    """``rows`` (an int index array, numpy) as a torch index, fewer than ``MIN_ROWS`` of them
    padded with copies of the first, so that each row's result is what a whole batch of
    ``MIN_ROWS`` rows or more gives it; the first ``len(rows)`` entries are ``rows``."""
    n = len(rows)
    if 0 < n < MIN_ROWS:
        rows = np.concatenate([rows, np.repeat(rows[:1], MIN_ROWS - n)])
    return torch.from_numpy(np.asarray(rows, dtype=np.int64))


def on_rows(fn, rows, *tensors):
    """``fn(*tensors)[rows]``, computed on those rows alone (``padded_index``): ``fn`` maps
    (B, ...) tensors to a (B, ...) result row by row, ``rows`` is an int index array (numpy)."""
    index = padded_index(rows)
    return fn(*(t[index] for t in tensors))[:len(rows)]


def bound_mean(u, scale=1.0):
    """The bounded Gaussian mean scale tanh(u) (``HAPPOConfig.bounded_mean``, ``mean_scale``)."""
    m = torch.tanh(u)
    return m if scale == 1.0 else scale * m


class Actor(nn.Module):
    """One agent's policy (no parameter sharing): diagonal Gaussian, state-independent log-std."""

    def __init__(self, obs_dim, act_dim, cfg):
        super().__init__()
        self.obs_norm = RunningNorm(obs_dim, clip=10.0 if cfg.feature_norm else 0.0)
        self.feature_norm = cfg.feature_norm
        self.bounded_mean = cfg.bounded_mean
        self.mean_scale = cfg.mean_scale  # HAPPOConfig.mean_scale: the bounded mean is mean_scale tanh u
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
        return bound_mean(m, self.mean_scale) if self.bounded_mean else m

    def mean_excess(self, obs, normalized=False):
        """(B, act): how far the mean's pre-activation u (tanh u is the mean) lies beyond
        +-``MEAN_BOUND``, squared; 0 inside. ``HAPPOConfig.mean_penalty`` weighs it in the loss."""
        u = run_mlp(self.mean_net, obs if normalized else self.inputs(obs))
        return torch.relu(u.abs() - MEAN_BOUND) ** 2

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

    @torch.inference_mode()
    def sample_rows(self, obs, rows, deterministic=False):
        """``sample(obs, deterministic)[rows]`` ((R, act), ``rows`` an int index array), the network
        run on those rows alone: the noise of all B rows is drawn as ``sample`` draws it, so the
        random stream after the call is the same as after ``sample``."""
        noise = None if deterministic else torch.randn(obs.shape[0], self.log_std.numel())  # (B, act)
        if not len(rows):
            return torch.empty(0, self.log_std.numel())
        mean = on_rows(self.mean, rows, obs)  # (R, act)
        return mean if deterministic else mean + self.std() * noise[torch.from_numpy(rows)]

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


class BoxBeta:
    """A Beta distribution per axis, moved from [0, 1] to the action box [-1, 1]: a = 2 x - 1.
    ``log_prob`` and ``entropy`` are per axis, as ``torch.distributions.Normal``'s are."""

    def __init__(self, alpha, beta):
        self.beta = torch.distributions.Beta(alpha, beta, validate_args=False)

    def log_prob(self, a):
        # the density of a = 2 x - 1 is half that of x; x kept off the edges, where log x = -inf
        x = ((a + 1.0) / 2.0).clamp(BETA_EDGE, 1.0 - BETA_EDGE)
        return self.beta.log_prob(x) - np.log(2.0)

    def entropy(self):
        return self.beta.entropy() + np.log(2.0)

    @property
    def mean(self):
        return 2.0 * self.beta.mean - 1.0

    def sample(self):
        return 2.0 * self.beta.sample() - 1.0


class DistActor(nn.Module):
    """What an actor given by its ``dist(obs, normalized)`` alone offers the rollout and the
    update: the distribution's mean, the joint log-probability, and a draw or the mean."""

    def mean(self, obs, normalized=False):
        """The distribution's mean, (B, act), for raw observations (or ``inputs(obs)``)."""
        return self.dist(obs, normalized).mean

    def log_prob(self, obs, act, normalized=False):
        """Joint log-probability of the action vector (sum over its dimensions), (B,)."""
        return self.dist(obs, normalized).log_prob(act).sum(-1)

    @torch.inference_mode()
    def sample(self, obs, deterministic=False):
        """An action for each row of ``obs``, (B, act): a draw, or the mean."""
        d = self.dist(obs)
        return d.mean if deterministic else d.sample()

    def sample_rows(self, obs, rows, deterministic=False):
        """``sample(obs, deterministic)[rows]``: a Beta's draw takes as many random numbers as
        its shapes ask for (rejection sampling), so every row is computed to keep the stream."""
        return self.sample(obs, deterministic)[torch.from_numpy(np.asarray(rows, dtype=np.int64))]


class BetaActor(DistActor):
    """An agent's policy as a Beta distribution per axis on the action box (Chou et al. 2017).

    Implementation detail (an option, ``HAPPOConfig.distribution="beta"``; the paper's actors
    are Gaussian): a Gaussian whose mean reaches the box's edge sends half its draws past it,
    where the env clips them to one action and the reward no longer tells them apart; a Beta
    draws only inside the box. Its shapes are alpha, beta = 1 + softplus(MLP(obs)), at least 1,
    so each axis's density is unimodal and vanishes at the edges; at the start (head gain 0.01)
    alpha = beta = 1 + log 2 on every axis: a mean of 0 and a std of 0.48. The entropy bonus
    pulls towards the uniform box (alpha = beta = 1), away from a corner.
    """

    def __init__(self, obs_dim, act_dim, cfg):
        super().__init__()
        self.obs_norm = RunningNorm(obs_dim, clip=10.0 if cfg.feature_norm else 0.0)
        self.feature_norm = cfg.feature_norm
        self.shape_net = mlp(obs_dim, cfg.hidden, 2 * act_dim, out_gain=0.01)
        self.act_dim = act_dim

    def inputs(self, obs):
        """The network's input for raw observations: normalised (Appendix B), or as they are."""
        return self.obs_norm.normalize(obs) if self.feature_norm else obs

    def shapes(self, obs, normalized=False):
        """alpha, beta (each (B, act)) for raw observations (or ``inputs(obs)`` already)."""
        z = run_mlp(self.shape_net, obs if normalized else self.inputs(obs))
        shapes = 1.0 + nn.functional.softplus(z)
        return shapes[..., :self.act_dim], shapes[..., self.act_dim:]

    def dist(self, obs, normalized=False):
        return BoxBeta(*self.shapes(obs, normalized))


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
