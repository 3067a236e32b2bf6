"""Why stage 3 at sigma 7 (sea state 5) is so much harder here than in the paper.

Run from the repo root: ``python -m experiments.stage3_difficulty``.
Plays the scripted controller and the committed seed-0 HARL-AC and DR policies (mean actions,
the DR wind, no adversary: the evaluation conditions) with and without the deck motion, at
sigma 4 and 7, and writes each condition's outcome rates, crash causes and the deck's heave
(std of its vertical offset over every played step) to ``results/experiments/stage3-difficulty/diagnose.csv``.
Stage 2 is stage 3 without the ocean (same spawn and bounds), so the two rows of one sigma
differ only by the waves.
"""

import os

import numpy as np

import catch_env as ce
from evaluation import format_row, play_counted
from experiments import ROOT, data_dir, parser
from runs import load_policy, write_csv
from scripted import scripted_policy

EPISODES, NUM_ENVS, SEED = 512, 64, 0
KEYS = ("policy", "stage", "sigma", "episodes", "success", "crash", "timeout", "capture_time_s",
        *(f"crash_{c}" for c in ce.CRASH_CAUSES[1:]), "heave_std_m")


def main():
    policies = {"scripted": scripted_policy}
    for run in ("harl-ac-seed0", "dr-seed0"):
        policies[run] = load_policy(os.path.join(ROOT, "results", "experiments", "paper-critics", run))
    rows = []
    for name, policy in policies.items():
        for sigma in (4.0, 7.0):
            for stage in (2, 3):
                env = ce.CatchEnv(NUM_ENVS, stage=stage, method="dr", seed=SEED, sigma=sigma)
                heave = []

                def act(obs, policy=policy, env=env, heave=heave):
                    heave.append(env.deck_offset[:, 2].copy())
                    return policy(obs)

                r = play_counted(act, env, EPISODES)
                env.close()
                rows.append({"policy": name, "stage": stage, "sigma": sigma, **r,
                             "heave_std_m": float(np.std(heave))})
                print(format_row(rows[-1], KEYS), flush=True)
    write_csv(os.path.join(data_dir("stage3-difficulty"), "diagnose.csv"), KEYS, rows)


if __name__ == "__main__":
    parser(__spec__.name, __doc__).parse_args()
    main()
