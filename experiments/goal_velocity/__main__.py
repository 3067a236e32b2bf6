"""Does the drone fail stage 3 because it cannot see where the goal is going?

Run from the repo root: ``python -m experiments.goal_velocity``.
In stage 3 the waves move the arm's base, so the goal (0.4 m above the flange) moves too
(heave std 0.15 m at sigma 4, 0.37 m at sigma 7: ``python -m experiments.stage3_difficulty``). The drone's 23-D obs
(DESIGN 3) has the goal's position but not its velocity. This plays the scripted controller
twice in the evaluation conditions (DR wind, no adversary, mean actions, waves on):

- ``scripted``: ``scripted.scripted_policy``, a PD law on the capture point's error and the drone's own
  velocity;
- ``scripted+goal-velocity``: ``scripted.scripted_goal_velocity_policy``, the same gains, the D term on the velocity relative to the
  goal, which it reads from the arm's obs (its end-effector linear velocity).

and writes each condition's rates and crash causes to
``results/experiments/goal-velocity/scripted.csv``.
"""

import os

import catch_env as ce
from evaluation import format_row, play_counted
from experiments import data_dir, parser
from runs import write_csv
from scripted import scripted_goal_velocity_policy, scripted_policy

EPISODES, NUM_ENVS, SEED = 512, 64, 0
KEYS = ("policy", "stage", "sigma", "episodes", "success", "crash", "timeout", "capture_time_s",
        *(f"crash_{c}" for c in ce.CRASH_CAUSES[1:]))


def main():
    rows = []
    for name, policy in (("scripted", scripted_policy), ("scripted+goal-velocity", scripted_goal_velocity_policy)):
        for sigma in (4.0, 7.0):
            env = ce.CatchEnv(NUM_ENVS, stage=3, method="dr", seed=SEED, sigma=sigma)
            try:
                r = play_counted(policy, env, EPISODES)
            finally:
                env.close()
            rows.append({"policy": name, "stage": 3, "sigma": sigma, **r})
            print(format_row(rows[-1], KEYS), flush=True)
    write_csv(os.path.join(data_dir("goal-velocity"), "scripted.csv"), KEYS, rows)


if __name__ == "__main__":
    parser(__spec__.name, __doc__).parse_args()
    main()
