"""The wind population's search: exploit the hardest member, explore its mirror images.

Implementation detail (an option, ``TrainConfig.wind_search``; not the paper's, which has one
wind agent and no search beyond its policy gradient): a wind agent whose mean sits in a corner
of the action box cannot leave it by its gradient (tanh' is near 0 there, and the way to another
corner runs through weaker winds), so a population's members stay in the corners they found
first while Team A learns to hold those, and the corners nobody plays become the hardest
(``experiments/gate``). Population-based training's exploit / explore (Jaderberg et al. 2017)
moves them: every ``every`` iterations of a stage with an adversary, the member against which
Team A succeeded most often (the weakest) becomes a copy of the one against which it succeeded
least (the hardest), its parameters and Adam moments, with one axis of its mean action mirrored
(the head's row and bias of that axis negated: mean_k -> -mean_k at every state), if the two
rates differ by at least ``margin``. So the population's hardest wind is kept, and its
neighbouring corners are tried in turn where the weakest one was.

| quantity                                   | code name             |
|--------------------------------------------|-----------------------|
| Team A's success against member k          | ``rates()[k]``         |
| weakest member w = argmax_k rate_k          | ``weakest``            |
| hardest member h = argmin_k rate_k          | ``hardest``            |
| axis mirrored, uniform over {x, y, z}      | ``axis``               |
"""

import numpy as np
import torch

from config import WIND_SEARCHES  # noqa: F401  (the options; search.WIND_SEARCHES too)


class MemberSearch:
    """Tallies of Team A's episodes by the wind member that played them (env i: member i % K),
    and the exploit / explore step. Its numpy generator is its own: with the search off, or
    before its first step, it draws nothing from the streams the rest of training uses."""

    def __init__(self, members, every, margin, seed):
        self.k, self.every, self.margin = members, every, margin
        self.rng = np.random.default_rng([seed, 0x5EA7C4])
        self.episodes, self.successes = np.zeros(members, dtype=np.int64), np.zeros(members, dtype=np.int64)
        self.iterations = 0  # adversarial iterations since the last step

    def record(self, envs, success):
        """Episodes that ended: ``envs`` their env indices (E,), ``success`` 0/1 (E,)."""
        member = np.asarray(envs, dtype=np.int64) % self.k
        np.add.at(self.episodes, member, 1)
        np.add.at(self.successes, member, np.asarray(success, dtype=np.int64))

    def rates(self):
        """Team A's success against each member since the last step, (K,) (NaN: no episode)."""
        return np.divide(self.successes, self.episodes, out=np.full(self.k, np.nan), where=self.episodes > 0)

    def step(self, actor, optimizer):
        """One adversarial iteration done; every ``every``-th: exploit / explore if due. Returns
        the move ({"weakest", "hardest", "axis", "gap"}) or None; tallies restart after a check."""
        self.iterations += 1
        if self.iterations < self.every:
            return None
        rates = self.rates()
        self.iterations, self.episodes[:], self.successes[:] = 0, 0, 0
        if np.isnan(rates).any():
            return None
        weakest, hardest = int(np.argmax(rates)), int(np.argmin(rates))
        gap = float(rates[weakest] - rates[hardest])
        if gap < self.margin or weakest == hardest:
            return None
        axis = int(self.rng.integers(3))
        copy_mirrored(actor.members[hardest], actor.members[weakest], axis, optimizer)
        return {"weakest": weakest, "hardest": hardest, "axis": axis, "gap": gap}

    def state_dict(self):
        return {"rng": self.rng.bit_generator.state, "episodes": self.episodes.tolist(),
                "successes": self.successes.tolist(), "iterations": self.iterations}

    def load_state_dict(self, state):
        self.rng.bit_generator.state = state["rng"]
        self.episodes[:], self.successes[:] = state["episodes"], state["successes"]
        self.iterations = int(state["iterations"])


def head(member):
    """The last Linear layer of a member's mean network (its rows: the action's axes)."""
    return member.mean_net[-1]


@torch.no_grad()
def copy_mirrored(source, target, axis, optimizer=None):
    """``target`` := ``source`` with axis ``axis`` of its mean mirrored; the optimizer's moments
    of target's parameters := source's, the first moment mirrored alike (the second is even)."""
    for p_t, p_s in zip(target.parameters(), source.parameters()):
        p_t.copy_(p_s)
    out = head(target)
    out.weight[axis].neg_()
    out.bias[axis].neg_()
    if optimizer is None:
        return
    mirrored = {id(out.weight), id(out.bias)}
    for p_t, p_s in zip(target.parameters(), source.parameters()):
        if p_s not in optimizer.state:
            optimizer.state.pop(p_t, None)
            continue
        state = {k: v.clone() if torch.is_tensor(v) else v for k, v in optimizer.state[p_s].items()}
        if id(p_t) in mirrored:
            state["exp_avg"][axis].neg_()
        optimizer.state[p_t] = state
