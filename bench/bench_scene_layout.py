"""Benchmark: how to lay N scenes out in PyBullet: arms as bodies, merged bodies, or clients.

Run by hand: ``python bench/bench_scene_layout.py [--sizes 16 64 128] [--groups 4 16 64]
[--clients 2 4 8] [--steps 100]``.
Could the N arms be one multibody, so that one ``resetJointStatesMultiDof`` call per step
replaces N? This measures both scenes in the same
process: N drones hovering over either N separate UR10 bodies (as ``CatchEnv`` builds them)
or bodies of G arms each, whose fixed roots hold the arms at the same grid origins; each
step re-poses every arm joint in one call per body and then calls ``stepSimulation``. It
prints the cost of the re-pose and of the physics step in each scene, and their ratios to
the separate scene's.

Then the same N scenes (one body per arm) split over K PyBullet clients of N / K scenes,
stepped one after the other in this process: the physics step's cost per scene grows with
the number of scenes in a client, so K clients can be cheaper than one.

Last, where that growth comes from: the physics step alone with the arms as ``CatchEnv``
loads them (six revolute joints, each with PyBullet's joint motor constraint, zero force),
with their joints welded (no motors), and welded with the links merged into one body.
"""

import argparse
import contextlib
import os
import re
import sys
import tempfile
import time

import numpy as np
import pybullet as p

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import catch_env as ce  # noqa: E402
import robots  # noqa: E402


def merged_urdf(origins):
    """URDF text of one body: a massless root with the UR10 (deck included) fixed at each origin."""
    body = robots.ur10_urdf().split('<robot name="ur10_on_deck">')[1].split("</robot>")[0]
    parts = ['<?xml version="1.0"?>', '<robot name="all_arms">', '<link name="root"><inertial><mass value="0"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/>'
             '</inertial></link>']
    for k, (x, y, z) in enumerate(origins):
        parts.append(re.sub(r'(name|link)="([a-z_0-9]+)"', lambda m: f'{m.group(1)}="{m.group(2)}_{k}"', body))
        parts.append(f'<joint name="mount_{k}" type="fixed"><parent link="root"/><child link="deck_{k}"/>'
                     f'<origin xyz="{x} {y} {z}"/></joint>')
    parts.append("</robot>")
    return "\n".join(parts)


@contextlib.contextmanager
def quiet_stdout():
    """Silence what C code writes to file descriptor 1 while the block runs."""
    sys.stdout.flush()
    saved, devnull = os.dup(1), os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def scene(num_envs, group, folder, welded=None):
    """A client set up as ``CatchEnv``'s, with ``num_envs`` drones and the arms, ``group`` to
    a body (1: one body per arm, as ``CatchEnv``); returns (client, [(body, joints)]).
    ``welded`` ("joints" or "merged") instead loads each arm with its joints fixed: PyBullet
    then makes no joint motor constraints for it, and "merged" also fuses its links into one
    rigid body."""
    c, origins = ce.connect_world(), ce.scene_origins(num_envs)
    if welded:
        path = os.path.join(folder, "ur10_welded.urdf")
        with open(path, "w") as f:
            f.write(robots.ur10_urdf().replace('type="revolute"', 'type="fixed"'))
        flags = p.URDF_MERGE_FIXED_LINKS if welded == "merged" else 0
        with quiet_stdout():  # PyBullet prints a line per merged link
            arms = [(p.loadURDF(path, o.tolist(), useFixedBase=True, flags=flags, physicsClientId=c), [])
                    for o in origins]
    elif group > 1:
        arms = []
        for start in range(0, num_envs, group):
            path = os.path.join(folder, f"arms_{start}_{group}.urdf")
            with open(path, "w") as f:
                f.write(merged_urdf(origins[start:start + group].tolist()))
            body = p.loadURDF(path, useFixedBase=True, physicsClientId=c)
            arms.append((body, [j for j in range(p.getNumJoints(body, physicsClientId=c))
                                if p.getJointInfo(body, j, physicsClientId=c)[2] == p.JOINT_REVOLUTE]))
    else:
        arms = [(p.loadURDF(robots.UR10_URDF, o.tolist(), useFixedBase=True, physicsClientId=c), list(range(6)))
                for o in origins]
    for body, joints in [a for a in arms if a[1]]:
        p.setJointMotorControlArray(body, joints, p.VELOCITY_CONTROL, forces=[0.0] * len(joints), physicsClientId=c)
    for o in origins:
        p.loadURDF(robots.QUADROTOR_URDF, (o + [0.0, 0.0, 1.8]).tolist(), physicsClientId=c)
    return c, arms


def bench(num_envs, group, steps, folder):
    """Seconds per step of (re-pose every arm joint, stepSimulation) in one scene."""
    c, arms = scene(num_envs, group, folder)
    rng = np.random.default_rng(0)
    poses = [[(np.tile(ce.ARM_DEFAULT_Q, len(j) // 6) + rng.uniform(-0.05, 0.05, len(j)))[:, None].tolist()
              for _, j in arms] for _ in range(16)]
    zeros = [[[0.0]] * len(j) for _, j in arms]
    t_pose = t_step = 0.0
    for k in range(steps + 10):
        t0 = time.perf_counter()
        for (body, joints), pose, zero in zip(arms, poses[k % 16], zeros):
            p.resetJointStatesMultiDof(body, joints, pose, zero, physicsClientId=c)
        t1 = time.perf_counter()
        p.stepSimulation(physicsClientId=c)
        if k >= 10:  # the first steps build the contact caches
            t_pose, t_step = t_pose + t1 - t0, t_step + time.perf_counter() - t1
    p.disconnect(c)
    return t_pose / steps, t_step / steps


def bench_clients(num_envs, clients, steps, folder, welded=None):
    """Seconds per round of ``stepSimulation`` on each of ``clients`` clients of N / K scenes
    (nothing re-posed), the arms loaded as ``scene`` does with ``welded``."""
    scenes = [scene(num_envs // clients, 1, folder, welded) for _ in range(clients)]
    for _ in range(10):  # the first steps build the contact caches
        for c, _ in scenes:
            p.stepSimulation(physicsClientId=c)
    t0 = time.perf_counter()
    for _ in range(steps):
        for c, _ in scenes:
            p.stepSimulation(physicsClientId=c)
    t = (time.perf_counter() - t0) / steps
    for c, _ in scenes:
        p.disconnect(c)
    return t


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100, help="timed steps per scene")
    parser.add_argument("--sizes", type=int, nargs="+", default=[16, 64, 128], help="batch sizes N")
    parser.add_argument("--groups", type=int, nargs="+", default=[4, 16, 64],
                        help="arms per merged body G (sizes not above N are timed)")
    parser.add_argument("--clients", type=int, nargs="+", default=[2, 4, 8],
                        help="clients K to split the N scenes over (where K divides N)")
    args = parser.parse_args()
    print(f"{'N':>5} {'arms/body':>9} {'re-pose ms':>11} {'physics ms':>11} {'re-pose x':>10} {'physics x':>10}")
    with tempfile.TemporaryDirectory() as folder:
        for n in args.sizes:
            base = bench(n, 1, args.steps, folder)
            for g in [1] + [g for g in args.groups if 1 < g <= n]:
                pose, step = base if g == 1 else bench(n, g, args.steps, folder)
                print(f"{n:>5} {g:>9} {pose * 1e3:>11.3f} {step * 1e3:>11.3f} {pose / base[0]:>10.2f} {step / base[1]:>10.2f}")
        print(f"\n{'N':>5} {'clients':>9} {'physics ms':>11} {'physics x':>10}")
        for n in args.sizes:
            one = bench_clients(n, 1, args.steps, folder)
            print(f"{n:>5} {1:>9} {one * 1e3:>11.3f} {1.0:>10.2f}")
            for k in [k for k in args.clients if 1 < k <= n and n % k == 0]:
                t = bench_clients(n, k, args.steps, folder)
                print(f"{n:>5} {k:>9} {t * 1e3:>11.3f} {t / one:>10.2f}")
        print(f"\n{'N':>5} {'arms':>14} {'physics ms':>11} {'physics x':>10}")
        for n in args.sizes:
            base = bench_clients(n, 1, args.steps, folder)
            for name, welded in (("joints+motors", None), ("welded", "joints"), ("welded+merged", "merged")):
                t = base if welded is None else bench_clients(n, 1, args.steps, folder, welded)
                print(f"{n:>5} {name:>14} {t * 1e3:>11.3f} {t / base:>10.2f}")


if __name__ == "__main__":
    main()
