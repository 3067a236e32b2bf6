"""Sec. 4.3, Table 2: evaluating trained policies across sea states, in and out of distribution.

The evaluation conditions are the same for every method (Sec. 5.2: "the same stochastic wind
setup that was used to train the baseline DR"): stage 3 scenes (normal spawn and bounds, deck
motion on), the two-process DR wind with the sea state's sigma (DESIGN 8), no adversary, no
learning, and the policies' mean actions. With sigma 0 the wind is calm, so the sea filter
stays at U = 0 and the deck does not move: "waves for sigma > 0".

Each of the N envs plays exactly ceil(episodes / N) episodes and only those count, so that
short episodes (crashes) are not over-represented by stopping at the first ``episodes``
endings (``counted_episodes``).

``eval`` does not write over an eval.csv of other conditions (``refuse_replacing``): the file
and its ``eval_exposure.csv`` are one evaluation of one checkpoint.

| symbol               | code name            | units |
|----------------------|----------------------|-------|
| sea state -> sigma   | ``constants.SEA_STATE_SIGMA`` | m/s |
| time to capture      | ``capture_time_s``   | s     |
"""

import math
import os

import numpy as np
import torch
from tqdm import tqdm

import catch_env as ce
import runs
from constants import SEA_STATE_SIGMA

EVAL_STAGE = 3  # Table 2: evaluation in the full task (waves on where the wind blows)
EVAL_KEYS = ("sea_state", "sigma", "episodes", "success", "crash", "timeout", "capture_time_s", "checkpoint_step")


def evaluate_sea_state(policy, sea_state, episodes, num_envs, seed, on_step=None, exposure=None):
    """Success, crash and timeout rates and the mean time to capture at one sea state.

    ``exposure`` (an ``exposure.Exposure``), if given, records the steps of the counted
    episodes as group ``sea state S`` (Sec. 5.1: the states the policy visits there).
    """
    if sea_state not in SEA_STATE_SIGMA:
        raise ValueError(f"unknown sea state {sea_state}; known: {sorted(SEA_STATE_SIGMA)} (DESIGN 8).")
    sigma = SEA_STATE_SIGMA[sea_state]
    r = play_in_stage3(policy, sigma, episodes, num_envs, seed, on_step=on_step, exposure=exposure,
                       group=f"sea state {sea_state}")
    return {"sea_state": sea_state, "sigma": sigma,
            **{k: r[k] for k in ("episodes", "success", "crash", "timeout", "capture_time_s")}}


def play_in_stage3(policy, sigma, episodes, num_envs, seed, method="dr", wind_constants=None, wind_decision_steps=1,
                   wind_model=None, **play):
    """``play_counted`` in fresh stage-3 scenes (waves on) at ``sigma``: the DR wind, or with
    ``method="harl-ac"`` the adversarial wind model driven by the policy's wind action, held
    ``wind_decision_steps`` steps; the wind's constants (``wind.WIND`` by default) may be
    replaced, and so may the DR wind itself: ``wind_model(num_envs)`` gives a wind with its
    interface (``heldout_winds.py``). The scenes are closed after."""
    kw = {} if wind_constants is None else {"wind_constants": wind_constants}
    env = ce.CatchEnv(num_envs, stage=EVAL_STAGE, method=method, seed=seed, sigma=sigma,
                      wind_decision_steps=wind_decision_steps, **kw)
    if wind_model is not None:
        env.wind = wind_model(num_envs)  # play_counted's reset starts every episode in it
    try:
        return play_counted(policy, env, episodes, **play)
    finally:
        env.close()


def play_counted(policy, env, episodes, on_step=None, exposure=None, group=None):
    """Play ``policy`` in ``env`` until each env has ended ceil(episodes / N) episodes.

    Returns the counted episodes' number, outcome rates, mean time to capture, and each
    crash cause's share of the episodes (``crash_<cause>``, DESIGN 4).
    """
    n = env.num_envs
    quota = math.ceil(episodes / n)
    played = np.zeros(n, dtype=int)
    counts = {"success": 0, "crash": 0, "timeout": 0}
    causes = np.zeros(len(ce.CRASH_CAUSES), dtype=int)
    capture_steps = []
    obs = env.reset()
    if exposure is not None:
        exposure.new_episodes()
    while (played < quota).any():
        counting = played < quota  # envs still playing a counted episode
        obs, _, _, _, info = env.step(policy(obs))
        if exposure is not None:
            exposure.record(group, info, counting)
        ended = info["success"] | info["crash"] | info["timeout"]
        counted = ended & counting
        for k in counts:
            counts[k] += int((info[k] & counted).sum())
        causes += np.bincount(info["crash_cause"][info["crash"] & counted], minlength=len(causes))
        capture_steps += info["episode_length"][info["success"] & counted].tolist()
        played += ended
        if on_step is not None:
            on_step(int(counted.sum()))
    total = sum(counts.values())
    return {"episodes": total, **{k: v / total for k, v in counts.items()},
            "capture_time_s": float(np.mean(capture_steps)) * ce.CONTROL_DT_S if capture_steps else float("nan"),
            **{f"crash_{name}": causes[k] / total for k, name in enumerate(ce.CRASH_CAUSES) if k}}


def counted_episodes(episodes, num_envs):
    """The episodes ``play_counted`` counts for ``episodes`` asked of ``num_envs`` envs: a whole
    number per env (eval.csv's ``episodes``)."""
    return math.ceil(episodes / num_envs) * num_envs


def eval_condition(row):
    """What an eval.csv row measured (a row of the file or one to be written): the sea state, the
    episodes counted and the checkpoint evaluated."""
    return f"sea state {row['sea_state']}, {row['episodes']} episodes, checkpoint {row['checkpoint_step']}"


def refuse_replacing(out, sea_states, episodes, checkpoint_step):
    """FileExistsError (one line naming --out and --overwrite) where OUT/eval.csv holds rows of
    other conditions than ``sea_states`` at ``episodes`` counted episodes of ``checkpoint_step``,
    or OUT/eval_exposure.csv other sea states; a file of the same conditions may be written again."""
    rows = [{"sea_state": s, "episodes": episodes, "checkpoint_step": checkpoint_step} for s in sea_states]
    for name, condition, wanted in (("eval.csv", eval_condition, [eval_condition(r) for r in rows]),
                                    ("eval_exposure.csv", lambda r: r["group"], [f"sea state {s}" for s in sea_states])):
        path = os.path.join(out, name)
        runs.refuse_replacing(path, runs.other_conditions(path, condition, wanted))


def evaluate(policy, sea_states, episodes, num_envs=64, seed=0, progress=True, exposure=None):
    """Evaluate a policy at every sea state; returns one row (dict) per sea state."""
    torch.set_num_threads(1)  # batches of N observations: threads only add overhead
    quota = counted_episodes(episodes, num_envs)
    rows = []
    with tqdm(total=quota * len(sea_states), unit="episode", disable=not progress) as bar:
        for s in sea_states:
            bar.set_postfix_str(f"sea state {s}")
            rows.append(evaluate_sea_state(policy, s, episodes, num_envs, seed, bar.update, exposure))
    return rows


def format_row(row, keys):
    """One result row as ``key=value`` pairs (floats to 3 decimals): the experiments' log lines."""
    return " ".join(f"{k}={row[k]:.3f}" if isinstance(row[k], float) else f"{k}={row[k]}" for k in keys)


def format_table(rows, label="sea_state", title="sea state"):
    """Rate rows as an aligned table, one line per row labelled by ``row[label]``: eval's
    sea states, attack's winds."""
    w = max([len(title)] + [len(str(r[label])) for r in rows])
    lines = [f"{title:>{w}} {'sigma':>6} {'episodes':>8} {'success':>8} {'crash':>6} {'timeout':>8} {'capture s':>9}"]
    for r in rows:
        lines.append(f"{r[label]:>{w}} {r['sigma']:>6.2f} {r['episodes']:>8} {r['success']:>8.3f} "
                     f"{r['crash']:>6.3f} {r['timeout']:>8.3f} {r['capture_time_s']:>9.2f}")
    return "\n".join(lines)
