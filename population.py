"""A population of K wind agents in one actor (Vinitsky et al. 2020), each row of a batch played by
its own member: an option of the kit (``HAPPOConfig.members``; the paper has one wind agent).

| symbol                                   | code name                    | shape        |
|------------------------------------------|------------------------------|--------------|
| K adversaries, one per row               | ``PopulationActor``          | (B, act)     |
| member k's distribution on its own rows  | ``MemberDist``               | (B, act)     |
| sum_{j<k} max(0, gap - |mu_j - mu_k|)    | ``MemberDist.crowding``      | (B,)         |
| mu_k(o) of all K members, batched        | ``members_mean``             | (K, R, act)  |
| members started on the box's corners     | ``start_on_corners``         |              |

``make_actor`` gives the actor a ``HAPPOConfig`` asks for: one (``networks.Actor``,
``networks.BetaActor``) or a population of them.
"""

import dataclasses
import itertools

import torch
from torch import nn

from constants import ACTOR_DISTRIBUTIONS
from networks import MEAN_BOUND, Actor, BetaActor, DistActor, RunningNorm, bound_mean, padded_index


class MemberDist:
    """The distributions of a population's members over one batch, each row its member's:
    ``weights`` (B, K) one-hot. ``log_prob``, ``entropy``, ``mean`` and ``sample`` per axis."""

    def __init__(self, dists, weights):
        self.dists, self.weights = dists, weights

    def _pick(self, values):  # (B, act) of each member -> each row's own member's, (B, act)
        return sum(w[..., None] * v for w, v in zip(self.weights.unbind(-1), values))

    def log_prob(self, a):
        return self._pick([d.log_prob(a) for d in self.dists])

    def entropy(self):
        return self._pick([d.entropy().expand_as(d.mean) for d in self.dists])

    @property
    def mean(self):
        return self._pick([d.mean for d in self.dists])

    def sample(self):
        return self._pick([d.sample() for d in self.dists])

    def crowding(self, gap):
        """(B,): at each row's state, the sum over member pairs j < k of max(0, gap - |m_j - m_k|),
        m the members' means (all members are evaluated on every row); 0 when all are gap apart."""
        means = [d.mean for d in self.dists]
        return sum(torch.relu(gap - ((a - b) ** 2).sum(-1).add(1e-12).sqrt())  # eps: a gradient near 0
                   for a, b in itertools.combinations(means, 2))


@torch.no_grad()
def start_on_corners(members):
    """Member k's head bias := MEAN_BOUND x the signs of corner k % 8 (``HAPPOConfig.member_init``):
    its mean, tanh(bias + W h) with W of gain 0.01, starts at ~0.964 x that corner at every state
    (x ``mean_scale``: at 1.1, 1.06 x the corner, past the box's edge, so the env plays the corner).
    Draws no random numbers: the rest of training's streams are as with the members at 0."""
    corners = list(itertools.product((1.0, -1.0), repeat=3))  # adversary.CORNERS' order
    if members[0].mean_net[-1].bias.numel() != 3:
        raise ValueError("member_init corners starts members on the corners of the wind's 3-D action box.")
    for k, member in enumerate(members):
        member.mean_net[-1].bias.copy_(MEAN_BOUND * torch.tensor(corners[k % len(corners)]))


class PopulationActor(DistActor):
    """K agents in one actor (a population of adversaries, Vinitsky et al. 2020): each row of a
    batch is played by the member its last K input columns name (one-hot, ``config.with_member``).

    Implementation detail (an option, ``HAPPOConfig.members``; the paper has one wind agent):
    the members are actors of ``cfg.distribution`` without parameter sharing; one normaliser
    serves their common inputs, and the one-hot columns pass through it unchanged. In an update
    the clipped surrogate and the entropy of a member come from its own rows only, so each
    learns from its own episodes; the crowding penalty (``MemberDist.crowding``), where it is
    on, evaluates every member on every row, so through it a member's parameters also get
    gradients from the other members' rows. The team's critic, which reads the one-hot too, and
    Team A learn from all rows.
    """

    def __init__(self, obs_dim, act_dim, cfg):
        super().__init__()
        self.k = cfg.members
        self.obs_norm = RunningNorm(obs_dim, clip=10.0 if cfg.feature_norm else 0.0)
        self.feature_norm = cfg.feature_norm
        one = dataclasses.replace(cfg, members=1, feature_norm=False, crowding_coef=0.0,  # normalised here, once
                                  member_init="zero")
        self.members = nn.ModuleList(make_actor(obs_dim - self.k, act_dim, one) for _ in range(self.k))
        if cfg.member_init == "corners":
            start_on_corners(self.members)

    def inputs(self, obs):
        """The normalised common inputs, then the one-hot member columns as they are."""
        z = self.obs_norm.normalize(obs) if self.feature_norm else obs
        return torch.cat([z[..., :-self.k], obs[..., -self.k:]], dim=-1)

    def split(self, obs, normalized=False):
        """(the members' common inputs, normalised; the one-hot (B, K))."""
        z = obs if normalized else self.inputs(obs)
        return z[..., :-self.k], z[..., -self.k:]

    def dist(self, obs, normalized=False):
        x, weights = self.split(obs, normalized)
        return MemberDist([m.dist(x, normalized=True) for m in self.members], weights)

    @torch.inference_mode()
    def sample_rows(self, obs, rows, deterministic=False):
        """``sample(obs, deterministic)[rows]`` ((R, act), ``rows`` an int index array): all K
        members on those rows alone (padded to ``MIN_ROWS``), in one batched product per layer
        (``members_mean``), each row then taking its own member's mean. Each Gaussian member's
        noise is drawn over all B rows, in member order, as ``MemberDist.sample`` draws it
        (``member_noise``); a population of Beta members is computed whole
        (``DistActor.sample_rows``)."""
        if not all(isinstance(m, Actor) for m in self.members):
            return super().sample_rows(obs, rows, deterministic)
        act, n = self.members[0].log_std.numel(), len(rows)
        noise = None if deterministic else member_noise(self.k, obs.shape[0], act)  # (K, B, act)
        if not n:
            return torch.empty(0, act)
        index = padded_index(rows)
        x = obs[index]  # (R', obs), R' = max(R, MIN_ROWS)
        z = (self.obs_norm.normalize(x) if self.feature_norm else x)[:, :-self.k]  # the common inputs, as ``split``
        who = x[:n, -self.k:].argmax(-1)  # (R,) the member that plays each row
        weights, std = self.stacked()
        first = self.members[0]
        mean = members_mean(weights, z.expand(self.k, -1, -1), first.bounded_mean, first.mean_scale)  # (K, R', act)
        mean = mean[who, torch.arange(n)]  # (R, act)
        return mean if deterministic else mean + std[who] * noise[who, index[:n]]

    def stacked(self):
        """The Gaussian members' layers as [(weight^T (K, in, out), bias (K, 1, out)), ...] and their stds
        (K, act), stacked once for every change of the parameters (their version counters)."""
        if not hasattr(self, "_params"):  # load_state_dict copies into these tensors: the list stays theirs
            self._params = list(self.parameters())
        versions = tuple(p._version for p in self._params)
        if getattr(self, "_stacked", (None,))[0] != versions:
            with torch.no_grad():
                layers = [(torch.stack([m.mean_net[j].weight for m in self.members]).transpose(1, 2),  # (K, in, out)
                           torch.stack([m.mean_net[j].bias for m in self.members]).unsqueeze(1))  # (K, 1, out)
                          for j, layer in enumerate(self.members[0].mean_net) if isinstance(layer, nn.Linear)]
                self._stacked = (versions, layers, torch.stack([m.std() for m in self.members]))
        return self._stacked[1:]

    def mean_excess(self, obs, normalized=False):
        """Each row's member's ``Actor.mean_excess``, (B, act)."""
        x, weights = self.split(obs, normalized)
        return MemberDist(None, weights)._pick([m.mean_excess(x, normalized=True) for m in self.members])


def member_noise(k, b, act):
    """(K, B, act) standard normals, the same numbers as K draws of (B, act) in turn: one draw
    when B * act is a multiple of 16 (CPU torch fills normals 16 at a time, so the two streams
    agree), K draws otherwise."""
    if (b * act) % 16 == 0:
        return torch.randn(k, b, act)
    return torch.stack([torch.randn(b, act) for _ in range(k)])


def members_mean(layers, x, bounded_mean, mean_scale=1.0):
    """Gaussian actors' means (``Actor.mean`` of normalised inputs), member k on ``x[k]``: (K, R, in)
    -> (K, R, act), one batched matrix product per layer for all K (``PopulationActor.stacked``'s
    layers; the same numbers as each member's layers on its own rows, ``MIN_ROWS``)."""
    for j, (weight_t, bias) in enumerate(layers):
        x = torch.baddbmm(bias, x, weight_t)  # (K, R, out)
        if j < len(layers) - 1:
            x = torch.relu(x)
    return bound_mean(x, mean_scale) if bounded_mean else x


def make_actor(obs_dim, act_dim, cfg):
    """The actor ``cfg`` asks for: ``Actor`` (Gaussian) or ``BetaActor`` (``cfg.distribution``),
    or a ``PopulationActor`` of ``cfg.members`` of them."""
    if cfg.members > 1:
        return PopulationActor(obs_dim, act_dim, cfg)
    kinds = {"gaussian": Actor, "beta": BetaActor}
    assert tuple(kinds) == ACTOR_DISTRIBUTIONS
    return kinds[cfg.distribution](obs_dim, act_dim, cfg)
