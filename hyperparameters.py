"""Appendix B, Table 3: the HAPPO hyperparameters as data, ``HAPPOConfig`` (with the kit's
implementation details beside them), and reading them back from a run's config.json.
Torch-free, so that the command line's ``--help`` and ``--wind-happo``'s errors can name
every key; ``happo.py`` learns with them.

| paper (Table 3)                    | code name                         |
|------------------------------------|-----------------------------------|
| hidden layers [128, 128]           | ``hidden``                        |
| actor / critic learning rate 5e-4  | ``actor_lr``, ``critic_lr``       |
| gamma 0.99, GAE lambda 0.95        | ``gamma``, ``lam``                |
| PPO clip 0.2, 5 epochs             | ``clip``, ``epochs``              |
| entropy coefficient 0.006          | ``entropy_coef``                  |
| max grad norm 10                   | ``max_grad_norm``                 |
| value / feature normalisation      | ``value_norm``, ``feature_norm``  |
"""

import dataclasses
from dataclasses import dataclass

from constants import ACTOR_DISTRIBUTIONS, STD_PARAMS

MEMBER_INITS = ("zero", "corners")  # HAPPOConfig.member_init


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
    # An option, "gaussian" by default (the paper's): the actors' distribution. "beta": a Beta
    # per axis on the action box (``networks.BetaActor``); the std options above are then unused.
    distribution: str = "gaussian"
    # An option, 1 by default (the paper's single wind agent): more than 1 makes each actor of the
    # team a population of that many (``population.PopulationActor``; Team B's, through
    # ``TrainConfig.wind_happo``), each env played by member ``env index % members``.
    members: int = 1
    # An option, 0 by default: the weight of a penalty on a Gaussian mean's pre-activation u
    # beyond +-2 (``networks.Actor.mean_excess``). With a tanh-bounded mean, a push towards the
    # box's edge drives u on without bound while tanh u hardly moves, and the mean then needs
    # as long to come back as it took to get there; the penalty keeps u where tanh still turns.
    mean_penalty: float = 0.0
    # An option, 0 by default: for a population (members > 1), the weight of a penalty on members
    # whose means come closer than ``member_gap`` (Euclidean, in the action box) at a state:
    # sum over pairs of max(0, gap - |mean_j - mean_k|) (``population.MemberDist.crowding``). Members
    # that learn alone can find the same best reply, two of three blowing one corner; the
    # penalty keeps them apart, so the population stays several adversaries.
    crowding_coef: float = 0.0
    member_gap: float = 1.0
    # An option, "zero" by default: where a population's members start. "zero": every member's
    # mean near 0 (the head's gain 0.01, as any actor). "corners": member k's mean starts at
    # tanh(2) = 0.964 x corner k % 8 of the box (the head's bias +-MEAN_BOUND, in
    # ``adversary.CORNERS``' order), so that from its first episode the population holds every
    # constant corner that ``attack`` enumerates, and its gradients start from there.
    member_init: str = "zero"
    # An option, 1 by default: the tanh-bounded Gaussian mean times this. At 1 the mean never
    # reaches the box's edge (tanh u < 1), so a member that holds a corner blows tanh(2) = 0.964
    # of it at the pre-activation ``member_init`` corners starts from, a touch weaker than the
    # corner ``attack`` holds at exactly +-1. Above 1 (1.1: the edge at u = 1.52, tanh' 0.17 there)
    # the mean passes the edge at a finite u, where the env's clip plays the corner itself, and
    # the mean's gradient still turns it back inside.
    mean_scale: float = 1.0

    def __post_init__(self):
        if self.std_param not in STD_PARAMS:
            raise ValueError(f"std_param must be one of {', '.join(STD_PARAMS)}; got {self.std_param!r}.")
        if self.distribution not in ACTOR_DISTRIBUTIONS:
            raise ValueError(f"distribution must be one of {', '.join(ACTOR_DISTRIBUTIONS)}; got "
                             f"{self.distribution!r}.")
        if not (isinstance(self.members, int) and self.members >= 1):
            raise ValueError(f"members must be a positive integer; got {self.members!r}.")
        if self.mean_penalty and not (self.distribution == "gaussian" and self.bounded_mean):
            raise ValueError("mean_penalty acts on a tanh-bounded Gaussian mean (distribution gaussian, "
                             "bounded_mean True).")
        if self.crowding_coef and self.members < 2:
            raise ValueError("crowding_coef keeps a population's members apart: it needs members of at least 2.")
        if self.member_init not in MEMBER_INITS:
            raise ValueError(f"member_init must be one of {', '.join(MEMBER_INITS)}; got {self.member_init!r}.")
        if self.member_init != "zero" and not (self.members >= 2 and self.distribution == "gaussian"
                                               and self.bounded_mean):
            raise ValueError("member_init corners starts a population of tanh-bounded Gaussian members on the "
                             "corners: it needs members of at least 2 (distribution gaussian, bounded_mean True).")
        if self.mean_scale != 1.0 and not (self.mean_scale > 0 and self.distribution == "gaussian"
                                            and self.bounded_mean):
            raise ValueError(f"mean_scale scales a tanh-bounded Gaussian mean (distribution gaussian, bounded_mean "
                             f"True) by a positive number; got {self.mean_scale!r}.")
        if self.std_param == "sigmoid" and self.max_log_std is not None:
            raise ValueError("max_log_std caps std = exp(p) only; std_param 'sigmoid' is bounded by itself.")


def happo_config_from_json(d):
    """A HAPPOConfig from its config.json dict (lists back to tuples). A config written before
    ``bounded_mean`` existed had unbounded means, so a missing entry reads as False."""
    d = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
    d.setdefault("bounded_mean", False)
    d.setdefault("max_log_std", None)  # likewise: older runs had no cap on the log-std
    d.setdefault("std_param", "exp")  # and every older run had std = exp(p)
    d.setdefault("distribution", "gaussian")  # and Gaussian actors
    d.setdefault("members", 1)  # and one agent each
    d.setdefault("mean_penalty", 0.0)  # and no penalty on the mean's pre-activation
    d.setdefault("crowding_coef", 0.0)  # and no penalty on members that crowd together
    d.setdefault("member_gap", 1.0)
    d.setdefault("member_init", "zero")  # and members that started near 0
    d.setdefault("mean_scale", 1.0)  # and means of tanh u alone
    return HAPPOConfig(**d)


HAPPO_KEYS = tuple(f.name for f in dataclasses.fields(HAPPOConfig))  # what --wind-happo may set
