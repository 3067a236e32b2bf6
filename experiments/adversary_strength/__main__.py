"""Can any Team A we have beat HARL-AC's stage-3 adversary at sigma's cap of 7?

Run from the repo root: ``python -m experiments.adversary_strength``; writes
``results/experiments/adversary-strength/against.csv``. A stage-3 target (>= 80 % success over the last 512 episodes in stage 3) needs Team A to
win more than 80 % at sigma 7 against the learned wind, or the bidirectional rule
(Sec. 3.5) lowers sigma until it wins 60-80 %. The evaluation's DR wind is not that
adversary: the learned wind sets the mean wind (up to V_max = 13 m/s), and through the sea
filter U the heave. This plays two Team A policies in stage 3 at sigma 7 (waves on, mean
actions for Team A) against four winds:

- ``dr``: the two-process DR wind (the evaluation's);
- ``learned, sampled``: the committed HARL-AC seed-0 wind actor, its actions drawn as in
  training;
- ``learned, mean``: the same actor's mean action;
- ``steady +x``: a constant full action on x (mean wind V_max tanh(1) = 9.9 m/s), the
  simplest strong adversary: it keeps U, and so the heave, high.

Team A: the scripted controller with its D term relative to the goal (the best we have:
../goal-velocity), and the committed HARL-AC seed-0 Team A. Writes ``against.csv``.
"""

import os

import numpy as np
import torch

import catch_env as ce
from evaluation import format_row, play_counted
from experiments import ROOT, data_dir, parser
from runs import load_policy, load_team, write_csv
from scripted import scripted_goal_velocity_policy

EPISODES, NUM_ENVS, SEED, SIGMA = 512, 64, 0, 7.0
RUN = os.path.join(ROOT, "results", "experiments", "paper-critics", "harl-ac-seed0")
KEYS = ("team_a", "wind", "episodes", "success", "crash", "timeout",
        *(f"crash_{c}" for c in ce.CRASH_CAUSES[1:]), "heave_std_m", "wind_speed_mean_mps")


def learned_wind(deterministic):
    actor = load_team(RUN, "B")[0].actors["wind"]

    @torch.no_grad()
    def wind(obs):
        return actor.act(torch.as_tensor(obs["wind"], dtype=torch.float32), deterministic)[0].numpy()

    return wind


def steady_x(obs):
    a = np.zeros((len(obs["wind"]), ce.WIND_ACT_DIM))
    a[:, 0] = 1.0
    return a


def main():
    torch.set_num_threads(1)
    torch.manual_seed(0)
    team_as = {"scripted+goal-velocity": scripted_goal_velocity_policy, "harl-ac-seed0": load_policy(RUN)}
    winds = {"dr": None, "learned, sampled": learned_wind(False), "learned, mean": learned_wind(True),
             "steady +x": steady_x}
    rows = []
    for a_name, team_a in team_as.items():
        for w_name, wind in winds.items():
            env = ce.CatchEnv(NUM_ENVS, stage=3, method="dr" if wind is None else "harl-ac", seed=SEED, sigma=SIGMA)
            heave, speed = [], []

            def act(obs, team_a=team_a, wind=wind, env=env, heave=heave, speed=speed):
                heave.append(env.deck_offset[:, 2].copy())
                speed.append(np.linalg.norm(env.wind_vel, axis=1))
                out = team_a(obs)
                if wind is not None:
                    out["wind"] = wind(obs)
                return out

            try:
                r = play_counted(act, env, EPISODES)
            finally:
                env.close()
            rows.append({"team_a": a_name, "wind": w_name, **{k: r[k] for k in KEYS if k in r}, "heave_std_m": float(np.std(heave)),
                         "wind_speed_mean_mps": float(np.mean(speed))})
            print(format_row(rows[-1], KEYS), flush=True)
    write_csv(os.path.join(data_dir("adversary-strength"), "against.csv"), KEYS, rows)


if __name__ == "__main__":
    parser(__spec__.name, __doc__).parse_args()
    main()
