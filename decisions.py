"""Team B's decision steps: the wind agent's MDP when it holds each action for k control steps.

The wind agent decides at each episode's first step and every k steps after
(``TrainConfig.wind_decision_steps``, ``wind.AdversarialWind``). It then learns as an agent
with a repeated action does (the action repeat, or frame skip, of Atari agents): one sample
per decision, its reward the sum of the rewards over the steps the action was held, and the
discount gamma per decision. Its decision is one of its own steps, so gamma = 0.99 per
decision of k = 25 steps (0.5 s) reaches over the whole 5 s episode, where per control step it
reached about 2 s.

A decision whose held steps run past the rollout's end has no known reward yet; it is left
out of the update (the boundary does not depend on the state, so what remains is an
unbiased sample), and the decision before it bootstraps from its value.

| quantity (per decision d, held over steps t_d .. t_d + k - 1 or to the episode's end) | name |
|---|---|
| R_d = sum of r_t over the held steps                          | ``rewards`` out |
| done_d = the episode ended on a held step                     | ``dones`` out   |
| V(s_{d+1}): the next decision's value; V(final obs) or 0 at an end | ``next_values`` out |
"""

import numpy as np


def held_action_steps(rewards, dones, boot, values, last_values, decides, last_decides):
    """Per-decision rewards, ends and next values of a (T, N) rollout, written at each decision's
    step (the other steps carry their decision's running numbers and are not used).

    ``rewards``, ``dones``, ``boot`` (the value after a step that ends an episode: V(final obs)
    at a bootstrapped time-out, else 0), ``values`` (V(s_t)) and ``decides`` (a new action at
    step t) are (T, N); ``last_values``, ``last_decides`` are those of the observation after
    the rollout. Returns (rewards, dones, next_values, learn), learn (T, N) bool marking the
    decisions whose held steps all lie in the rollout. With every step a decision the inputs
    come back unchanged: rewards, dones, and next values V(s_{t+1}) or ``boot`` at an end.
    """
    T = rewards.shape[0]
    out_r, out_d, out_v = np.zeros_like(rewards), np.zeros_like(dones), np.zeros_like(values)
    complete = np.zeros(rewards.shape, dtype=bool)
    acc, end_d, end_v = np.zeros_like(rewards[0]), np.zeros_like(dones[0]), np.zeros_like(values[0])
    seen_end = np.zeros(rewards.shape[1], dtype=bool)  # a held action ends at t or later in the rollout
    next_decides, next_values = np.asarray(last_decides, dtype=bool), last_values
    for t in reversed(range(T)):
        ends = next_decides | (dones[t] > 0)  # the held action's last step is t
        acc = np.where(ends, rewards[t], rewards[t] + acc)
        end_d = np.where(ends, dones[t], end_d)
        end_v = np.where(ends, np.where(dones[t] > 0, boot[t], next_values), end_v)
        seen_end = ends | seen_end
        out_r[t], out_d[t], out_v[t], complete[t] = acc, end_d, end_v, seen_end
        next_decides, next_values = np.asarray(decides[t], dtype=bool), values[t]
    return out_r, out_d, out_v, np.asarray(decides, dtype=bool) & complete
