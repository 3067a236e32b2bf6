"""What a training run logs: the columns of progress.csv and transitions.csv (the glossary
of keys in docs/implementation.md) and how one iteration's row is made from the Trainer's state."""

import numpy as np

import adversary
import catch_env as ce

WINDOW_EPISODES = 512  # outcome rates in the log: the last 512 finished episodes
LOSS_KEYS = ("drone_policy_loss", "arm_policy_loss", "wind_policy_loss", "value_loss_A", "value_loss_B",
             "drone_entropy", "arm_entropy", "wind_entropy", "drone_approx_kl", "arm_approx_kl", "wind_approx_kl")
TIMING_KEYS = ("wall_s", "steps_per_s")  # the only columns that differ between same-seed runs
CRASH_KEYS = tuple(f"crash_{cause}" for cause in ce.CRASH_CAUSES[1:])  # bounds, deck, arm, flip
PROGRESS_KEYS = (("iteration", "env_step", "stage", "sigma", "r_bar", "success", "crash", "timeout")
                 + CRASH_KEYS + ("episodes",) + tuple(f"r_{t}" for t in ce.rewards.TEAM_A_TERMS + ce.rewards.TEAM_B_TERMS)
                 + LOSS_KEYS + adversary.DIAGNOSTIC_KEYS + TIMING_KEYS)
TRANSITION_KEYS = ("batch", "env_step", "from_stage", "to_stage", "r_bar")
AUTHORITY_KEYS = ("authority", "wind_tau_mean_s", "wind_a_max_mps2")  # a run whose rule moves the wind's authority
SEARCH_KEYS = ("member_success", "search_move")  # a run whose wind population searches (search.py)


def progress_keys(cfg):
    """progress.csv's columns for run ``cfg``: ``PROGRESS_KEYS``, and where the bidirectional rule
    moves the wind's authority (``TrainConfig.authority_rule``) its level and wind model after the
    iteration, and where the wind population searches (``TrainConfig.wind_search``) Team A's success
    against each member and the move, at each check (the other runs' files keep the columns they
    were written with)."""
    return (PROGRESS_KEYS + (AUTHORITY_KEYS if cfg.authority_rule == "bidirectional" else ())
            + (SEARCH_KEYS if getattr(cfg, "wind_search", "none") != "none" else ()))


def mean_terms(term_buf, T):
    """Each reward term's mean over the envs, averaged over the T steps: name -> float. The
    per-step means are added in step order, as a running sum would (the logged values do not
    depend on how the rollout stored them)."""
    out = {}
    for name, values in term_buf.items():
        total = 0.0
        for m in np.array(values).mean(axis=1).tolist():  # (T,) means over the N envs
            total += m
        out[name] = total / T
    return out


def progress_row(trainer, batch, logs, outcomes, iter_s, wall_s):
    window = np.array(trainer.window, dtype=float).reshape(-1, 4)  # success, crash, timeout, cause
    rates = window[:, :3].mean(0) if len(window) else np.full(3, np.nan)
    causes = {key: float(np.mean(window[:, 3] == k)) if len(window) else np.nan
              for k, key in enumerate(CRASH_KEYS, start=1)}
    row = {"iteration": trainer.iteration, "env_step": trainer.env_step, "stage": trainer.stage,
           "sigma": trainer.sigma, "r_bar": trainer.curriculum.r_bar if trainer.curriculum else np.nan,
           "success": rates[0], "crash": rates[1], "timeout": rates[2], **causes, "episodes": len(outcomes),
           "steps_per_s": trainer.cfg.steps_per_iter / iter_s, "wall_s": wall_s}
    row.update({f"r_{k}": v for k, v in batch["terms"].items()})
    row["r_A"] = float(batch["reward"]["A"].mean())
    row.update(logs)
    row.update(adversary_row(trainer, batch))
    if trainer.moves_authority:
        c = trainer.env.wind.constants
        row.update(authority=trainer.authority, wind_tau_mean_s=c.tau_mean_s, wind_a_max_mps2=c.a_max_mps2)
    row.update(trainer.search_log)
    return row


def adversary_row(trainer, batch):
    """The wind agent's diagnostics (``adversary.diagnostics``) over its decisions in the batch
    (every step where it decides every step); empty where it does not learn (stages 0-1, dr,
    baseline-ss4)."""
    if "wind_mean" not in batch:
        return {}
    decisions = batch["decides"] if trainer.holds else np.ones(batch["done"].shape, dtype=bool)  # (T, N)
    return adversary.diagnostics(batch["wind_mean"][decisions], batch["act"]["wind"][decisions],
                                 trainer.env.wind.constants.v_max(trainer.stage))
