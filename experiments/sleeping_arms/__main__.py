"""Do sleeping arms change the catch task? The same episodes with the arms allowed to sleep
(the env's default) and with every arm kept awake.

Run from the repo root: ``python -m experiments.sleeping_arms [--steps 1000] [--num-envs 64]``.

In each stage, two envs of the same seed take the same actions: the scripted controller with
noise on the drone's action, random arm actions (so the arms move and are hit) and random wind
actions. Per env it finds the first step at which any observation differs between the two,
and whether that env's drone was touching its arm or deck at that step (a contact is where a
sleeping arm can answer differently: it is woken by the touch). It prints, per stage, the
envs that ever differ, how many of those first differed at a contact, the largest difference
and the outcome counts of each run, and writes them to results/experiments/sleeping-arms/equivalence.csv.
"""

import csv
import os

import numpy as np
import pybullet as p

import catch_env as ce
from experiments import data_dir, parser
from scripted import scripted_policy


def drones_in_contact(env):
    """(N,) bool: env i's drone touches something (its arm or deck: scenes never meet)."""
    touching = np.zeros(env.num_envs, bool)
    for cp in p.getContactPoints(physicsClientId=env.client):
        for body in (cp[1], cp[2]):
            i = env.body_env.get(body)
            if i is not None and env.drone_ids[i] == body:
                touching[i] = True
    return touching


def run(stage, steps, num_envs, awake, seed=3):
    """Observations (steps, N, 60), contacts (steps, N) and outcome counts of one run."""
    env = ce.CatchEnv(num_envs, stage=stage, seed=seed)
    if awake:
        env.keep_arms_awake()
    obs = env.reset()
    rng = np.random.default_rng(seed + 1)
    observed, contacts, outcomes = [], [], {"success": 0, "crash": 0, "timeout": 0}
    for _ in range(steps):
        a = scripted_policy(obs)
        a["drone"] = np.clip(a["drone"] + rng.normal(0.0, 0.3, a["drone"].shape), -1, 1)
        a["arm"] = rng.uniform(-0.6, 0.6, a["arm"].shape)
        a["wind"] = rng.uniform(-1, 1, a["wind"].shape)
        obs, _, _, _, info = env.step(a)
        observed.append(np.concatenate([obs["drone"], obs["arm"]], axis=1))
        contacts.append(drones_in_contact(env))
        for k in outcomes:
            outcomes[k] += int(info[k].sum())
    env.close()
    return np.array(observed), np.array(contacts), outcomes


def main():
    cli = parser(__spec__.name, __doc__)
    cli.add_argument("--steps", type=int, default=1000, help="control steps per run")
    cli.add_argument("--num-envs", type=int, default=64, help="scenes per run")
    args = cli.parse_args()
    rows = []
    for stage in range(4):
        asleep, touch, out_asleep = run(stage, args.steps, args.num_envs, awake=False)
        awake, _, out_awake = run(stage, args.steps, args.num_envs, awake=True)
        diff = np.abs(asleep - awake).max(axis=2)  # (steps, N)
        differing = np.flatnonzero((diff > 0).any(axis=0))
        first = [int(np.argmax(diff[:, i] > 0)) for i in differing]
        at_contact = sum(bool(touch[s, i]) for s, i in zip(first, differing))
        rows.append({"stage": stage, "envs": args.num_envs, "steps": args.steps,
                     "envs_differing": len(differing), "first_difference_at_a_contact": at_contact,
                     "earliest_difference_step": min(first) if first else "",
                     "max_abs_difference": float(diff.max()),
                     **{f"{k}_asleep": v for k, v in out_asleep.items()},
                     **{f"{k}_awake": v for k, v in out_awake.items()}})
        r = rows[-1]
        print(f"stage {stage}: {r['envs_differing']} of {args.num_envs} envs differ "
              f"({at_contact} first at a contact), max |diff| {r['max_abs_difference']:.3g}; "
              f"success/crash/timeout asleep {tuple(out_asleep.values())}, awake {tuple(out_awake.values())}")
    with open(os.path.join(data_dir("sleeping-arms"), "equivalence.csv"), "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


if __name__ == "__main__":
    main()
