"""A trained Team A replayed: the committed HARL-AC run's drone and arm at one sea state.

Run from any folder: ``python examples/replay_team_a.py [RUN_DIR] [--sea-state S]`` (default
the repository's ``results/harl-ac-seed0`` at sea state 5). It loads the run's Team A
(``runs.load_policy``: the actors' mean actions, the wind action zero) and plays one episode
in each of 16 scenes in the evaluation conditions (``evaluation.py``: stage 3, the DR wind at
the sea state's sigma, waves on), then prints how each ended. It writes nothing; ``python
harlac.py eval`` is the full evaluation and ``python harlac.py play`` draws a GIF.
"""

import argparse
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
import openmp  # noqa: E402, F401  (before torch loads)
from constants import CONTROL_DT_S, SEA_STATE_SIGMA  # noqa: E402

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("run_dir", nargs="?", default=os.path.relpath(os.path.join(ROOT, "results", "harl-ac-seed0")),
                    help="run folder of `harlac.py train` (default: the repository's results/harl-ac-seed0)")
parser.add_argument("--sea-state", type=int, default=5, choices=sorted(SEA_STATE_SIGMA), help="default 5")
args = parser.parse_args()
run_dir, sea_state = args.run_dir, args.sea_state
if not os.path.isfile(os.path.join(run_dir, "checkpoint.pt")):
    parser.error(f"{run_dir} holds no checkpoint.pt: give a run folder of `harlac.py train`.")

import catch_env as ce  # noqa: E402  (torch and PyBullet after the flags: --help answers at once)
import runs  # noqa: E402

policy = runs.load_policy(run_dir)  # obs -> actions of the checkpoint's actors
print(f"{run_dir}: Team A after {policy.env_step:,} env steps of training, at sea state {sea_state} "
      f"(Dryden sigma {SEA_STATE_SIGMA[sea_state]:g} m/s)")

n = 16
env = ce.CatchEnv(n, stage=3, method="dr", seed=0, sigma=SEA_STATE_SIGMA[sea_state])
obs = env.reset()
ended = np.full(n, "", dtype=object)  # how each scene's first episode ended
length = np.zeros(n, dtype=int)
while (ended == "").any():
    obs, _, _, _, info = env.step(policy(obs))
    for outcome in ("success", "crash", "timeout"):
        now = info[outcome] & (ended == "")
        ended[now], length[now] = outcome, info["episode_length"][now]
env.close()

for outcome in ("success", "crash", "timeout"):
    mine = ended == outcome
    times = f", after {length[mine].mean() * CONTROL_DT_S:.2f} s on average" if mine.any() else ""
    print(f"{outcome:>8}: {mine.sum():2d} of {n}{times}")
