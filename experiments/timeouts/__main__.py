"""What a timed-out episode looks like: late arrival, or arrival and a broken hold?

Run from the repo root: ``python -m experiments.timeouts [--runs ...]``.
Plays committed policies in stage 3 (DR wind at the given sigmas, waves on) with their actions
at their means (evaluation) and drawn as in training, and sorts every
timed-out episode by what happened in it (DESIGN 4: a catch needs 150 consecutive steps
inside the 0.5 m sphere below 3 m/s, so an episode must be inside by step 100 to succeed):

- ``never``: the capture point was never inside;
- ``late``: first inside after step 100, too late for 150 steps;
- ``broken``: inside by step 100, but the hold was broken and never completed.

For the broken ones it also counts what broke the hold (left the sphere, or too fast) and
the longest hold. Writes ``results/experiments/timeouts/anatomy.csv``.
"""

import os

import numpy as np
import torch

import catch_env as ce
from evaluation import format_row
from experiments import ROOT, data_dir, parser
from runs import load_policy, write_csv

LAST_START = ce.EPISODE_STEPS - ce.CAPTURE_HOLD_STEPS  # 100: the last step a hold can start
KEYS = ("policy", "sigma", "actions", "episodes", "success", "crash", "timeout", "never", "late",
        "broken", "broken_by_leaving", "broken_by_speed", "broken_longest_hold_median",
        "first_inside_step_median_success", "spawn_m_timeout_median", "spawn_m_success_median")


def anatomy(policy, sigma, episodes, num_envs=64, seed=0):
    env = ce.CatchEnv(num_envs, stage=3, method="dr", seed=seed, sigma=sigma)
    goal0 = env.nominal_goal
    obs = env.reset()
    n = num_envs
    first_in = np.full(n, -1)
    breaks_leave, breaks_speed, longest = np.zeros(n, int), np.zeros(n, int), np.zeros(n, int)
    spawn = np.linalg.norm(obs["drone"][:, ce.DRONE_OBS["pos"]] - goal0, axis=1)
    quota = -(-episodes // n)  # each env plays this many counted episodes (as evaluation does)
    played = np.zeros(n, int)
    rows = []
    while (played < quota).any():
        hold_before = env.hold.copy()
        obs, _, _, _, info = env.step(policy(obs))
        dist = info["distance"]
        # the env's own hold counter after the step, before any auto-reset (DESIGN 4's rule)
        hold = np.rint(info["final_clock"][:, 1] * ce.CAPTURE_HOLD_STEPS).astype(int)
        inside = hold > 0
        step = env.steps.copy()
        ended = info["success"] | info["crash"] | info["timeout"]
        step = np.where(ended, info["episode_length"], step)
        newly = inside & (first_in < 0)
        first_in[newly] = step[newly]
        broke = (hold_before > 0) & ~inside & ~info["success"]
        breaks_leave += broke & (dist >= ce.CAPTURE_RADIUS_M)
        breaks_speed += broke & (dist < ce.CAPTURE_RADIUS_M)
        longest = np.maximum(longest, hold)
        for i in np.flatnonzero(ended & (played < quota)):
            outcome = "success" if info["success"][i] else "crash" if info["crash"][i] else "timeout"
            rows.append((outcome, first_in[i], breaks_leave[i], breaks_speed[i], longest[i], spawn[i]))
        played += ended
        first_in[ended], breaks_leave[ended], breaks_speed[ended], longest[ended] = -1, 0, 0, 0
        spawn[ended] = np.linalg.norm(obs["drone"][ended][:, ce.DRONE_OBS["pos"]] - goal0, axis=1)
    env.close()
    out = {k: sum(r[0] == k for r in rows) / len(rows) for k in ("success", "crash", "timeout")}
    t = [r for r in rows if r[0] == "timeout"]
    never = [r for r in t if r[1] < 0]
    late = [r for r in t if r[1] > LAST_START]
    broken = [r for r in t if 0 <= r[1] <= LAST_START]
    out.update(never=len(never) / len(rows), late=len(late) / len(rows), broken=len(broken) / len(rows),
               broken_by_leaving=float(np.mean([r[2] for r in broken])) if broken else float("nan"),
               broken_by_speed=float(np.mean([r[3] for r in broken])) if broken else float("nan"),
               broken_longest_hold_median=float(np.median([r[4] for r in broken])) if broken else float("nan"),
               first_inside_step_median_success=float(np.median([r[1] for r in rows if r[0] == "success"])),
               spawn_m_timeout_median=float(np.median([r[5] for r in t])) if t else float("nan"),
               spawn_m_success_median=float(np.median([r[5] for r in rows if r[0] == "success"])))
    return {"episodes": len(rows), **out}


def main():
    cli = parser(__spec__.name, __doc__)
    cli.add_argument("--runs", nargs="+", default=["results/experiments/paper-critics/harl-ac-seed0", "results/experiments/paper-critics/dr-seed3"],
                        help="run folders whose final checkpoints to play")
    cli.add_argument("--sigmas", type=float, nargs="+", default=[4.5, 7.0], help="DR wind sigmas (m/s)")
    cli.add_argument("--episodes", type=int, default=512, help="episodes per condition")
    args = cli.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)  # the sampled actions' draws
    rows = []
    for run in args.runs:
        for label in ("mean", "sampled"):
            policy = load_policy(os.path.join(ROOT, run), deterministic=label == "mean")
            for sigma in args.sigmas:
                r = {"policy": os.path.basename(run), "sigma": sigma, "actions": label,
                     **anatomy(policy, sigma, args.episodes)}
                rows.append(r)
                print(format_row(r, KEYS), flush=True)
    write_csv(os.path.join(data_dir("timeouts"), "anatomy.csv"), KEYS, rows)


if __name__ == "__main__":
    main()
