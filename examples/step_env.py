"""Make an environment and step it: 64 scenes of stage 1 flown by the scripted controller.

Run from any folder: ``python examples/step_env.py`` (or, from the repository root, ``python -m
examples.step_env``). It plays 250 control steps (one episode's time limit, 5 s) and prints
each team's reward per env, summed over the steps, the outcome counts of the episodes that
ended, and one named slice of an observation layout.
"""

import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import catch_env as ce  # noqa: E402
from scripted import scripted_policy  # noqa: E402

env = ce.CatchEnv(num_envs=64, stage=1, method="harl-ac", seed=0)  # DIRECT client; gui=True for a window
obs = env.reset()  # {"drone": (64, 23), "arm": (64, 37), "wind": (64, 19)}
returns = {"A": np.zeros(64), "B": np.zeros(64)}
outcomes = {"success": 0, "crash": 0, "timeout": 0}
for _ in range(250):
    actions = scripted_policy(obs)  # {"drone": (64, 4), "arm": (64, 6), "wind": (64, 3)} in [-1, 1]
    obs, rewards, terminated, truncated, info = env.step(actions)
    for team in returns:  # rewards["A"], rewards["B"]: (64,), this step's
        returns[team] += rewards[team]
    for k in outcomes:  # info["success"/"crash"/"timeout"]: (64,) bool, the episodes that ended now
        outcomes[k] += int(info[k].sum())
    # info["reward_terms"]: each weighted reward term by name; info["final_obs"]: obs before auto-reset
env.set_stage(3, sigma=7.0)  # curriculum stage (Table 1) and Dryden sigma, for what comes next
env.close()

for team, r in returns.items():
    print(f"Team {team} reward over 250 steps, per env: mean {r.mean():8.2f}, min {r.min():8.2f}, max {r.max():8.2f}")
print("episodes ended: " + ", ".join(f"{k} {v}" for k, v in outcomes.items()))
print(f"ce.DRONE_OBS['ee_pos'] = {ce.DRONE_OBS['ee_pos']}: the end effector's position in the drone's observation")
