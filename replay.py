"""Watching a trained policy: ``python harlac.py play RUN_DIR``.

Plays episodes of a run's Team A (mean actions) in the evaluation conditions of one sea
state (``evaluation.py``: stage 3 scene, DR wind, waves where the wind blows) in a single
scene, and writes an animated GIF rendered headless with PyBullet's TinyRenderer (DIRECT
mode, no display needed), or shows it in PyBullet's GUI at real time.

A small green sphere marks the goal (``GOAL_ABOVE_EE_M`` above the flange); it has no
collision shape, so it changes nothing in the physics.

The GIF's comment says what it shows (``play_condition``: run, checkpoint, sea state, episodes,
seed); ``play`` does not write over a GIF that shows something else, or says nothing, without
``--overwrite`` (``refuse_replacing``): a GIF has no rows to keep, and a figure of the docs may
be one.

| name                | meaning                                         | units |
|---------------------|-------------------------------------------------|-------|
| ``FRAME_EVERY``     | control steps per GIF frame (2 -> 25 frames/s)  | steps |
| ``CAMERA``          | distance, yaw, pitch of the camera              | m, deg, deg |
"""

import os
import time

import numpy as np
import pybullet as p

import catch_env as ce
import runs
from constants import CONTROL_DT_S, SEA_STATE_SIGMA
from evaluation import EVAL_STAGE

FRAME_EVERY = 2
CAMERA = (3.2, 40.0, -12.0)
IMAGE_SIZE = (400, 300)


def decorate(env):
    """Colours for env 0's deck and arm, and a visual-only sphere at its goal (returned)."""
    for link, rgba in [(-1, [0.35, 0.45, 0.55, 1.0])] + [(k, [0.25, 0.3, 0.4, 1.0]) for k in range(6)]:
        p.changeVisualShape(env.arm_ids[0], link, rgbaColor=rgba, physicsClientId=env.client)
    shape = p.createVisualShape(p.GEOM_SPHERE, radius=0.06, rgbaColor=[0.1, 0.8, 0.2, 1.0],
                                physicsClientId=env.client)
    return p.createMultiBody(baseMass=0.0, baseVisualShapeIndex=shape, basePosition=[0, 0, -10],
                             physicsClientId=env.client)


def place_goal_marker(env, marker, obs):
    goal = env.origins[0] + obs["drone"][0, ce.DRONE_OBS["ee_pos"]] + [0.0, 0.0, ce.GOAL_ABOVE_EE_M]
    p.resetBasePositionAndOrientation(marker, goal.tolist(), [0, 0, 0, 1], physicsClientId=env.client)


def render_frame(env, size=IMAGE_SIZE):
    """One RGB frame (H, W, 3) uint8 of env 0, looking at its nominal goal."""
    dist, yaw, pitch = CAMERA
    target = env.origins[0] + env.nominal_goal - [0.0, 0.0, 0.5]
    view = p.computeViewMatrixFromYawPitchRoll(target.tolist(), dist, yaw, pitch, 0.0, 2,
                                               physicsClientId=env.client)
    proj = p.computeProjectionMatrixFOV(60.0, size[0] / size[1], 0.1, 30.0, physicsClientId=env.client)
    _, _, rgba, _, _ = p.getCameraImage(size[0], size[1], view, proj, renderer=p.ER_TINY_RENDERER,
                                        physicsClientId=env.client)
    return np.asarray(rgba, dtype=np.uint8).reshape(size[1], size[0], 4)[:, :, :3]


def play(policy, sea_state, episodes=1, seed=0, gui=False, first_success=False):
    """Play ``episodes`` episodes in one scene; returns (outcomes, frames).

    outcomes: one (outcome name, length in steps) per episode played ("nonfinite" for a
    physics blow-up, which the env resets like any other ending). frames: a list of
    (H, W, 3) arrays, every ``FRAME_EVERY`` steps (none with ``gui``). With
    ``first_success`` the frames kept are those of the first successful episode (the
    others are played and reported, their frames dropped), and playing stops there.
    """
    if sea_state not in SEA_STATE_SIGMA:
        raise ValueError(f"unknown sea state {sea_state}; known: {sorted(SEA_STATE_SIGMA)} (DESIGN 8).")
    env = ce.CatchEnv(1, stage=EVAL_STAGE, method="dr", seed=seed, sigma=SEA_STATE_SIGMA[sea_state], gui=gui)
    outcomes, frames, episode_frames = [], [], []
    try:
        marker = decorate(env)
        obs = env.reset()
        while len(outcomes) < episodes:
            place_goal_marker(env, marker, obs)
            if gui:
                time.sleep(CONTROL_DT_S)
            elif env.steps[0] % FRAME_EVERY == 0:
                episode_frames.append(render_frame(env))
            obs, _, _, _, info = env.step(policy(obs))
            ended = [k for k in ("success", "crash", "timeout", "nonfinite") if info[k][0]]
            if ended:
                outcomes.append((ended[0], int(info["episode_length"][0])))
                if not first_success:
                    frames += episode_frames
                elif ended[0] == "success":
                    frames = episode_frames
                    break
                episode_frames = []
    finally:
        env.close()
    return outcomes, frames


def play_condition(run_dir, checkpoint_step, sea_state, episodes, seed, first_success):
    """What a GIF of ``play`` shows, as its comment says it."""
    kept = "the first success of " if first_success else ""
    return (f"harlac.py play: {os.path.normpath(run_dir)}, checkpoint {checkpoint_step}, sea state {sea_state}, "
            f"{kept}{episodes} episode(s), seed {seed}")


def gif_condition(path):
    """A GIF's comment ("" where it has none)."""
    from PIL import Image

    with Image.open(path) as image:
        return image.info.get("comment", b"").decode("utf-8", "replace")


def refuse_replacing(path, condition):
    """FileExistsError (one line naming --gif and --overwrite) where ``path`` is a GIF that does
    not say it shows ``condition``."""
    if os.path.exists(path) and (shown := gif_condition(path)) != condition:
        raise FileExistsError(f"{path} shows {shown.removeprefix('harlac.py play: ') or 'something it does not name'}"
                              + runs.replacing_advice(path, "--gif"))


def write_gif(path, frames, fps=1.0 / (FRAME_EVERY * CONTROL_DT_S), condition=""):
    """An animated GIF of the frames at real time (25 frames/s for FRAME_EVERY = 2), its comment
    ``condition`` (``play_condition``)."""
    from PIL import Image

    if not frames:
        raise ValueError("no frames to write: no episode was kept (with --first-success: none succeeded).")
    images = [Image.fromarray(f) for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(round(1000 / fps)), loop=0,
                   comment=condition.encode())
    return path
