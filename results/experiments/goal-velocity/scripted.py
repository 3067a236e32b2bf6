"""Does the drone fail stage 3 because it cannot see where the goal is going?

Run from the repo root: ``python results/experiments/goal-velocity/scripted.py``.
In stage 3 the waves move the arm's base, so the goal (0.4 m above the flange) moves too
(heave std 0.15 m at sigma 4, 0.37 m at sigma 7: ../stage3-difficulty). The drone's 23-D obs
(DESIGN 3) has the goal's position but not its velocity. This plays the scripted controller
twice in the evaluation conditions (DR wind, no adversary, mean actions, waves on):

- ``scripted``: as in catch_env, a PD law on the capture point's error and the drone's own
  velocity;
- ``scripted+goal-velocity``: the same gains, the D term on the velocity relative to the
  goal, which it reads from the arm's obs (its end-effector linear velocity).

and writes each condition's rates and crash causes to ``scripted.csv`` beside this file.
"""

import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
sys.path.insert(0, ROOT)
import catch_env as ce  # noqa: E402
from evaluation import format_row, play_counted, write_csv  # noqa: E402

EPISODES, NUM_ENVS, SEED = 512, 64, 0
KEYS = ("policy", "stage", "sigma", "episodes", "success", "crash", "timeout", "capture_time_s",
        *(f"crash_{c}" for c in ce.CRASH_CAUSES[1:]))


def scripted_relative(obs):
    """The scripted controller with the drone's velocity taken relative to the goal's."""
    drone = obs["drone"].copy()
    drone[:, ce.DRONE_OBS["lin_vel"]] -= obs["arm"][:, ce.ARM_OBS["ee_lin_vel"]]
    return ce.scripted_policy({**obs, "drone": drone})


def main():
    rows = []
    for name, policy in (("scripted", ce.scripted_policy), ("scripted+goal-velocity", scripted_relative)):
        for sigma in (4.0, 7.0):
            env = ce.CatchEnv(NUM_ENVS, stage=3, method="dr", seed=SEED, sigma=sigma)
            try:
                r = play_counted(policy, env, EPISODES)
            finally:
                env.close()
            rows.append({"policy": name, "stage": 3, "sigma": sigma, **r})
            print(format_row(rows[-1], KEYS), flush=True)
    write_csv(os.path.join(os.path.dirname(os.path.abspath(__file__)), "scripted.csv"), KEYS, rows)


if __name__ == "__main__":
    main()
