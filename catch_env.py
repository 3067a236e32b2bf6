"""Sec. 3.1 and Appendix D: the catch task, N scenes of UR10-on-deck + quadrotor in one client.

One PyBullet DIRECT client (GUI optional) holds all N scenes on a grid; each scene has its own
origin and every position the agents see is relative to it. The API is PettingZoo's parallel
style, batched: ``reset() -> obs`` and ``step(actions) -> obs, rewards, terminated,
truncated, info`` with ``obs``/``actions`` dicts keyed ``drone``, ``arm``, ``wind`` of (N, dim)
arrays (layouts: DESIGN 3, named slices in ``task.py``) and ``rewards`` keyed by team ``A``, ``B``.
Each env resets on its own when its episode ends; ``info["final_obs"]`` keeps the last
observation of an ended episode for bootstrapping at a time-out.

One control step (dt = 0.02 s, DESIGN 2):
1. wind velocity from ``wind.py`` (the wind agent's action for ``harl-ac``, stochastic else),
   quadratic drag on the drone from the relative air velocity;
2. drone: collective thrust + body rates through the rate controller (below);
   arm: joint position targets q_0 + ``ARM_ACTION_SCALE_RAD`` * a (held at q_0 in stage 0);
   deck: ``sea.py`` offsets move the arm's base (stage 3 only);
3. one physics step; read the state once into named arrays;
4. outcome (DESIGN 4, ``task.episode_outcome``), reward terms (``rewards.py``), auto-reset, observations.

The drone's rate controller and thrust mapping, and the arm's joint servo, are in
``control.py`` (Implementation details: the paper gives no controller).

Arm servo (Implementation detail): the UR10 is driven as an ideal joint servo (``control.
arm_servo_step``), integrated in NumPy and set as a kinematic pose in PyBullet before each physics step, where
its links collide with the drone. An industrial arm's own controller tracks joint targets far
faster than a 50 Hz policy acts; simulating PyBullet motor constraints for it instead cost
more than the rest of the scene (bench/bench_env.py). So that gravity does not move the
motorless links within a step, the world has no gravity and the drone's weight is applied
as an external force with its thrust.

A kinematic arm has nothing for PyBullet to integrate between re-poses (zero velocity, no
gravity, no motor force), so the arms are loaded with ``URDF_ENABLE_SLEEPING``: an arm at
rest for 2 s (100 steps: the physics step halves there) falls asleep and skips the
articulated-body dynamics, about half of the physics step at N = 64 (``python
bench/bench_env.py --compare-awake``); a re-pose moves a sleeping arm's links and their
collision shapes all the same, and a drone's contact wakes it. The drone never sleeps: its
thrust must act every step.

| symbol               | code name            | units |
|----------------------|----------------------|-------|
| dt                   | ``CONTROL_DT_S``     | s     |
| p, q, v, w (drone)   | ``drone_pos`` ...    | m, -, m/s, rad/s (env frame; quaternions x y z w) |
| goal                 | ``goal``             | m: ``GOAL_ABOVE_EE_M`` above the flange |
| capture point        | ``capture``          | m: ``Quadrotor.capture_offset_m`` below the centre |
| F_wind               | ``wind_force``       | N     |
"""

import numpy as np
import pybullet as p

import rewards
import robots
from constants import CONTROL_DT_S, EPISODE_STEPS, GRAVITY_MPS2
from control import (arm_servo_step, deck_rotation, matrix_to_quat, matvec, quat_to_matrix, rate_controller,
    thrust_from_action)
from curriculum import get_stage
from robots import ARM_DEFAULT_Q, QUADROTOR, cross
from sea import Sea
from task import (ACT_DIMS, ARM_ACT, ARM_ACT_DIM, ARM_OBS, ARM_OBS_DIM, ARM_SAFE_LINKS, CAPTURE_HOLD_STEPS,
    CAPTURE_RADIUS_M, CAPTURE_SPEED_MPS, CRASH_CAUSES, DRONE_ACT, DRONE_ACT_DIM, DRONE_OBS, DRONE_OBS_DIM,
    GOAL_ABOVE_EE_M, METHODS, WIND_ACT, WIND_ACT_DIM, WIND_OBS, WIND_OBS_DIM, crash_cause, episode_outcome,
    layout, sample_spawn)  # noqa: F401 (the env's API: ce.DRONE_OBS ...)
from wind import WIND, AdversarialWind, StochasticWind, drag_force

PHYSICS_SUBSTEPS = 1  # DESIGN 11: 1/50 s x 1 is stable here and the fastest
SCENE_SPACING_M = 20.0  # grid pitch: no scene can reach another (bounds 2.5 m, reach 1.5 m)
ARM_ACTION_SCALE_RAD = 0.5  # Implementation detail: joint target = q_0 + 0.5 rad * a
def connect_world(gui=False):
    """A PyBullet client set up as the env's world: no gravity (the drone's weight is an
    external force), the control step as the physics step, deterministic contact order."""
    c = p.connect(p.GUI if gui else p.DIRECT)
    p.setGravity(0, 0, 0, physicsClientId=c)
    p.setPhysicsEngineParameter(fixedTimeStep=CONTROL_DT_S, numSubSteps=PHYSICS_SUBSTEPS,
                                deterministicOverlappingPairs=1, physicsClientId=c)
    return c


def scene_origins(num_envs):
    """World origins (N, 3) of N scenes on a square grid ``SCENE_SPACING_M`` apart."""
    side = int(np.ceil(np.sqrt(num_envs)))
    grid = np.stack(np.meshgrid(np.arange(side), np.arange(side), indexing="ij"), -1)
    origins = np.zeros((num_envs, 3))
    origins[:, :2] = grid.reshape(-1, 2)[:num_envs] * SCENE_SPACING_M
    return origins


class CatchEnv:
    """N scenes of the catch task in one PyBullet client (Sec. 3.1, Appendix D)."""

    def __init__(self, num_envs, stage=0, method="harl-ac", seed=0, sigma=None, gui=False,
                 reward_weights=rewards.REWARD_WEIGHTS, wind_constants=WIND, wind_decision_steps=1):
        """``wind_constants``: the wind model's L, V, a_max and V_max per stage (``wind.WIND``
        by default; ``harlac.py sweep`` varies V_max); ``wind_decision_steps``: how often the
        wind agent takes a new action (``wind.AdversarialWind``; harl-ac only)."""
        if method not in METHODS:
            raise ValueError(f"method {method!r} is not one of {METHODS}.")
        if num_envs < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}.")
        if not (isinstance(PHYSICS_SUBSTEPS, int) and PHYSICS_SUBSTEPS >= 1):
            raise ValueError("PHYSICS_SUBSTEPS must be a whole number >= 1: the physics step "
                             "CONTROL_DT_S / PHYSICS_SUBSTEPS must divide the control step exactly.")
        self.num_envs, self.method, self.weights = num_envs, method, reward_weights
        self.rng = np.random.default_rng(seed)
        self.client = c = connect_world(gui)
        self.origins = scene_origins(num_envs)
        self.arm_ids, self.drone_ids = [], []
        for o in self.origins:
            arm = p.loadURDF(robots.UR10_URDF, o.tolist(), useFixedBase=True, flags=p.URDF_ENABLE_SLEEPING,
                             physicsClientId=c)  # the kinematic arm may sleep (module docstring)
            drone = p.loadURDF(robots.QUADROTOR_URDF, (o + [0, 0, 3]).tolist(), physicsClientId=c)
            # Collision groups: drones meet arms (group 1) but never each other; scenes are
            # SCENE_SPACING_M apart, so no drone can reach another scene's arm.
            for link in range(-1, 7):
                p.setCollisionFilterGroupMask(arm, link, 1, 2, physicsClientId=c)
            p.setCollisionFilterGroupMask(drone, -1, 2, 1, physicsClientId=c)
            p.changeDynamics(drone, -1, linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
            p.setJointMotorControlArray(arm, range(6), p.VELOCITY_CONTROL, forces=[0.0] * 6,
                                        physicsClientId=c)  # no motors: a kinematic servo
            self.arm_ids.append(arm)
            self.drone_ids.append(drone)
        self.body_env = {b: i for i, b in enumerate(self.drone_ids)}
        self.body_env.update({b: i for i, b in enumerate(self.arm_ids)})
        self.wind = (AdversarialWind(num_envs, wind_constants, wind_decision_steps) if method == "harl-ac"
                     else StochasticWind(num_envs, wind_constants))
        self.sea = Sea(num_envs)
        ee_pos, _ = robots.ur10_fk(ARM_DEFAULT_Q)
        self.nominal_goal = ee_pos[0] + [0.0, 0.0, GOAL_ABOVE_EE_M]  # base frame
        self.nonfinite_resets = 0
        self._joints = list(range(6))
        self._default_pose = [[x] for x in ARM_DEFAULT_Q.tolist()]
        self._zero_vel = [[0.0]] * 6
        self._frozen_kinematics = None  # stage 0 (arm upright, deck still): computed once
        self._alloc()
        self.set_stage(stage, sigma)

    # ----------------------------------------------------------------- set-up and reset
    def _alloc(self):
        n = self.num_envs
        z3 = lambda: np.zeros((n, 3))  # noqa: E731
        self.drone_pos, self.drone_vel, self.drone_angvel = z3(), z3(), z3()
        self.drone_quat = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        self.q, self.qd = np.tile(ARM_DEFAULT_Q, (n, 1)), np.zeros((n, 6))
        self.prev_drone_action, self.prev_arm_action = np.zeros((n, 4)), np.zeros((n, 6))
        self.wind_vel, self.wind_force = z3(), z3()
        self.deck_offset, self.deck_rate = np.zeros((n, 5)), np.zeros((n, 5))
        self.steps = np.zeros(n, dtype=int)
        self.hold = np.zeros(n, dtype=int)

    def set_stage(self, stage, sigma=None):
        """Switch every env to a curriculum stage (Table 1), reset them all; returns the obs.

        ``sigma`` is the Dryden intensity; by default the stage's Table 1 value. Episodes in
        progress are dropped (they report no outcome).
        """
        self.stage_cfg = get_stage(stage)
        self.stage = stage
        self.sigma = self.stage_cfg.sigma if sigma is None else float(sigma)
        self._reset_envs(np.arange(self.num_envs))
        return self._observe()

    def reset(self):
        """Reset every env; returns the observation dict."""
        return self.set_stage(self.stage, self.sigma)

    def _reset_envs(self, ids):
        c, cfg = self.client, self.stage_cfg
        spawn = sample_spawn(self.rng, len(ids), cfg.spawn_radius_m)
        yaw = self.rng.uniform(-0.5, 0.5, size=len(ids))
        self.sea.reset(ids, self.rng)
        self.wind.reset(ids)
        for k, i in enumerate(ids):
            o = self.origins[i]
            p.resetBasePositionAndOrientation(self.arm_ids[i], o.tolist(), [0, 0, 0, 1], physicsClientId=c)
            self._set_arm_pose(i, self._default_pose)
            start = o + self.nominal_goal + spawn[k]
            quat = p.getQuaternionFromEuler([0.0, 0.0, yaw[k]])
            p.resetBasePositionAndOrientation(self.drone_ids[i], start.tolist(), quat, physicsClientId=c)
            p.resetBaseVelocity(self.drone_ids[i], [0, 0, 0], [0, 0, 0], physicsClientId=c)
        self.q[ids], self.qd[ids] = ARM_DEFAULT_Q, 0.0
        self.steps[ids] = 0
        self.hold[ids] = 0
        self.prev_drone_action[ids] = 0.0
        self.prev_arm_action[ids] = 0.0
        self.wind_vel[ids] = 0.0
        self.wind_force[ids] = 0.0
        self.deck_offset[ids] = 0.0
        self.deck_rate[ids] = 0.0
        self._read_state(ids)

    def _set_arm_pose(self, i, pose):
        """Set arm i's joints kinematically; ``pose`` is a list of six one-element lists."""
        p.resetJointStatesMultiDof(self.arm_ids[i], self._joints, pose, self._zero_vel,
                                   physicsClientId=self.client)

    def _read_state(self, ids):
        """Read the drone's state once into the named arrays (env frame) for envs ``ids``.

        The arm's joint state is the servo's own (``q``, ``qd``), set into PyBullet each step.
        """
        c, rows = self.client, []
        for i in np.asarray(ids).tolist():  # one row (pos 3, quat 4, lin vel 3, ang vel 3) per drone
            (pos, quat), (lin, ang) = (p.getBasePositionAndOrientation(self.drone_ids[i], physicsClientId=c),
                                       p.getBaseVelocity(self.drone_ids[i], physicsClientId=c))
            rows.append(pos + quat + lin + ang)
        state = np.array(rows)
        self.drone_pos[ids] = state[:, 0:3] - self.origins[ids]
        self.drone_quat[ids] = state[:, 3:7]
        self.drone_vel[ids] = state[:, 7:10]
        self.drone_angvel[ids] = state[:, 10:13]
        self.drone_R = quat_to_matrix(self.drone_quat)

    # ----------------------------------------------------------------- kinematics
    def _arm_kinematics(self):
        """End-effector pose and velocity in the env frame from joint states and deck motion."""
        if self.stage_cfg.arm_frozen and not self.stage_cfg.ocean:  # stage 0: all constant
            if self._frozen_kinematics is None:
                self._frozen_kinematics = self._base_kinematics()
            return self._frozen_kinematics
        if not self.stage_cfg.ocean:  # the deck stands still: the base frame is the env frame
            return self._base_kinematics()
        ee_base, R_base, v_base, w_base = self._base_kinematics()
        deck_R = deck_rotation(self.deck_offset[:, 3], self.deck_offset[:, 4])
        r = matvec(deck_R, ee_base)
        ee_pos = self.deck_offset[:, :3] + r
        ee_R = deck_R @ R_base
        roll_rate, pitch_rate = self.deck_rate[:, 3], self.deck_rate[:, 4]
        deck_w = np.zeros_like(r)  # w of R = Ry(pitch) Rx(roll): pitch' e_y + Ry(pitch) roll' e_x
        deck_w[:, 0] = roll_rate * np.cos(self.deck_offset[:, 4])
        deck_w[:, 1] = pitch_rate
        deck_w[:, 2] = -roll_rate * np.sin(self.deck_offset[:, 4])
        ee_vel = self.deck_rate[:, :3] + cross(deck_w, r) + matvec(deck_R, v_base)
        ee_angvel = deck_w + matvec(deck_R, w_base)
        return ee_pos, ee_R, ee_vel, ee_angvel

    def _base_kinematics(self):
        """Flange position, rotation, linear and angular velocity in the arm's base frame."""
        frames = robots.ur10_frames(self.q)  # (N, 7, 4, 4)
        twist = matvec(robots.ur10_jacobian(frames), self.qd)  # (N, 6)
        return frames[:, 6, :3, 3], frames[:, 6, :3, :3], twist[:, :3], twist[:, 3:]

    # ----------------------------------------------------------------- the control step
    def _check_actions(self, actions):
        out = {}
        agents = ("drone", "arm", "wind") if self.method == "harl-ac" else ("drone", "arm")
        for agent in agents:
            if agent not in actions:
                raise KeyError(f"actions has no {agent!r} entry; expected keys {agents}.")
            a = np.asarray(actions[agent], dtype=float)
            if a.shape != (self.num_envs, ACT_DIMS[agent]):
                raise ValueError(f"actions[{agent!r}] has shape {a.shape}; expected "
                                 f"({self.num_envs}, {ACT_DIMS[agent]}).")
            out[agent] = np.clip(a, -1.0, 1.0)  # DESIGN 12: clip before mapping
        if self.stage_cfg.arm_frozen:  # stage 0: the arm holds upright whatever its actor says
            out["arm"] = np.zeros_like(out["arm"])
        return out

    def _apply_wind(self, actions):
        """Step 1: wind velocity (Appendix A) and its drag on the drone (DESIGN 5)."""
        if self.method == "harl-ac":
            self.wind_vel = self.wind.step(actions["wind"][:, WIND_ACT["wind"]], self.sigma, self.stage, self.rng)
        else:
            self.wind_vel = self.wind.step(self.sigma, self.stage, self.rng)
        self.wind_force = drag_force(self.wind_vel, self.drone_vel, QUADROTOR.cda_m2)

    def _apply_controls(self, a):
        """Step 2: drone thrust and rate-controller torque, arm joint targets, deck motion."""
        c, R = self.client, self.drone_R
        thrust = thrust_from_action(a["drone"][:, DRONE_ACT["thrust"]][:, 0])
        force = R[:, :, 2] * thrust[:, None] + self.wind_force
        force[:, 2] -= QUADROTOR.mass_kg * GRAVITY_MPS2  # weight (the world has no gravity)
        force = force.tolist()
        rates = a["drone"][:, DRONE_ACT["body_rates"]] * np.asarray(QUADROTOR.max_rate_radps)
        torque = rate_controller(R, self.drone_angvel, rates).tolist()
        pos = (self.drone_pos + self.origins).tolist()
        frame = p.WORLD_FRAME
        for i, d in enumerate(self.drone_ids):
            p.applyExternalForce(d, -1, force[i], pos[i], frame, physicsClientId=c)
            p.applyExternalTorque(d, -1, torque[i], frame, physicsClientId=c)
        if not self.stage_cfg.arm_frozen:
            targets = ARM_DEFAULT_Q + ARM_ACTION_SCALE_RAD * a["arm"][:, ARM_ACT["joint_targets"]]
            self.q, self.qd = arm_servo_step(self.q, targets)
            pose = self.q[:, :, None].tolist()
            for i in range(self.num_envs):
                self._set_arm_pose(i, pose[i])
        if self.stage_cfg.ocean:
            wind_speed = np.linalg.norm(self.wind_vel, axis=1)
            offset = self.sea.step(wind_speed, self.steps * CONTROL_DT_S, self.stage)
            # Implementation detail: the deck's velocity is that of the teleported base over
            # the step (a finite difference), so it also holds the change of the wave
            # amplitudes as the sea state U rises or falls.
            self.deck_rate = (offset - self.deck_offset) / CONTROL_DT_S
            self.deck_offset = offset
            quat = matrix_to_quat(deck_rotation(self.deck_offset[:, 3], self.deck_offset[:, 4]))
            base = self.origins + self.deck_offset[:, :3]
            for i, arm in enumerate(self.arm_ids):
                p.resetBasePositionAndOrientation(arm, base[i].tolist(), quat[i].tolist(), physicsClientId=c)

    def _contacts(self):
        """Crash causes from the contact list: 'deck' (arm root link) or 'arm' (links 0-2)."""
        deck, arm = np.zeros(self.num_envs, bool), np.zeros(self.num_envs, bool)
        for cp in p.getContactPoints(physicsClientId=self.client):
            body_a, body_b, link_a, link_b = cp[1], cp[2], cp[3], cp[4]
            if body_a in self.body_env and self.drone_ids[self.body_env[body_a]] == body_a:
                body_a, body_b, link_a, link_b = body_b, body_a, link_b, link_a
            i = self.body_env.get(body_b)
            if i is None or self.drone_ids[i] != body_b:
                continue
            if link_a == -1:
                deck[i] = True
            elif link_a not in ARM_SAFE_LINKS:
                arm[i] = True
        return deck, arm

    def step(self, actions):
        """One control step of every env; see the module docstring for the order."""
        a = self._check_actions(actions)
        self._apply_wind(a)
        self._apply_controls(a)
        p.stepSimulation(physicsClientId=self.client)
        self.steps += 1
        all_ids = np.arange(self.num_envs)
        self._read_state(all_ids)
        kinematics = self._arm_kinematics()
        ee_pos, ee_R = kinematics[:2]
        R = self.drone_R
        goal = ee_pos + [0.0, 0.0, GOAL_ABOVE_EE_M]
        capture = self.drone_pos - QUADROTOR.capture_offset_m * R[:, :, 2]
        dist = np.linalg.norm(capture - goal, axis=1)
        speed = np.linalg.norm(self.drone_vel, axis=1)

        cause = self._crash_cause(R)
        nonfinite = ~(np.isfinite(self.drone_pos).all(1) & np.isfinite(self.drone_vel).all(1)
                      & np.isfinite(self.q).all(1) & np.isfinite(self.qd).all(1))
        self.hold, success, crash, timeout = episode_outcome(dist, speed, self.hold, self.steps, cause, nonfinite)

        state = {"dist_m": dist, "drone_vel": self.drone_vel, "drone_up": R[:, :, 2],
                 "ee_axis": ee_R[:, :, 2], "joint_dev": self.q - ARM_DEFAULT_Q, "joint_vel": self.qd,
                 "arm_action": a["arm"], "prev_arm_action": self.prev_arm_action,
                 "wind_force": self.wind_force, "step": self.steps, "episode_steps": EPISODE_STEPS,
                 "success": success, "crash": crash, "timeout": timeout}
        r_a, r_b, terms = rewards.team_rewards(state, CONTROL_DT_S, self.weights)
        r_a, r_b = np.where(nonfinite, 0.0, r_a), np.where(nonfinite, 0.0, r_b)
        self.prev_drone_action, self.prev_arm_action = a["drone"], a["arm"]

        obs = self._observe(kinematics)
        final_clock = self.episode_clock()
        done = success | crash | timeout | nonfinite
        info = {"success": success, "crash": crash, "timeout": timeout,
                "crash_cause": np.where(crash, cause, 0), "nonfinite": nonfinite,
                "episode_length": np.where(done, self.steps, 0), "distance": dist,
                "tilt_rad": np.arccos(np.clip(R[:, 2, 2], -1.0, 1.0)), "wind": self.wind_vel.copy(),
                "wind_force": self.wind_force.copy(),
                "reward_terms": terms,
                "final_obs": {k: v.copy() for k, v in obs.items()}, "final_clock": final_clock}
        ids = np.flatnonzero(done)
        if len(ids):
            self.nonfinite_resets += int(nonfinite.sum())
            self._reset_envs(ids)
            obs = self._observe()
        info["nonfinite_resets"] = self.nonfinite_resets
        terminated = success | crash | nonfinite
        return obs, {"A": r_a, "B": r_b}, terminated, timeout, info

    def episode_clock(self):
        """Where each env is in its episode, (N, 2): elapsed steps / 250 and the hold counter
        / 150 (DESIGN 4), for the current observation. Not in any agent's obs (DESIGN 3); a
        critic may read it (``config.TrainConfig.critic_sees_clock``). ``info["final_clock"]``
        keeps it for an episode that just ended."""
        return np.stack([self.steps / EPISODE_STEPS, self.hold / CAPTURE_HOLD_STEPS], axis=1)

    def _crash_cause(self, R):
        """DESIGN 4: crash causes, as indices into CRASH_CAUSES (0 = none)."""
        cfg = self.stage_cfg
        rel = self.drone_pos - self.deck_offset[:, :3] - self.nominal_goal
        out = (np.abs(rel[:, :2]) > cfg.bounds_half_m).any(1) | (rel[:, 2] > cfg.bounds_half_m)
        out |= self.drone_pos[:, 2] < self.deck_offset[:, 2]  # below the deck's top
        deck, arm = self._contacts()
        flip = R[:, 2, 2] < 0.0  # body z axis pointing down
        return crash_cause(out, deck, arm, flip)

    def _observe(self, kinematics=None):
        """DESIGN 3: the three agents' observations from the named state arrays."""
        ee_pos, ee_R, ee_vel, ee_angvel = kinematics or self._arm_kinematics()
        n = self.num_envs
        drone = np.empty((n, DRONE_OBS_DIM))
        for name, value in (("pos", self.drone_pos), ("quat", self.drone_quat),
                            ("lin_vel", self.drone_vel), ("ang_vel", self.drone_angvel),
                            ("prev_action", self.prev_drone_action), ("ee_pos", ee_pos),
                            ("wind_force", self.wind_force)):
            drone[:, DRONE_OBS[name]] = value
        arm = np.empty((n, ARM_OBS_DIM))
        for name, value in (("joint_pos", self.q), ("joint_vel", self.qd), ("ee_pos", ee_pos),
                            ("ee_quat", matrix_to_quat(ee_R)), ("ee_lin_vel", ee_vel),
                            ("ee_ang_vel", ee_angvel), ("prev_action", self.prev_arm_action),
                            ("drone_pos", self.drone_pos), ("wind", self.wind_vel)):
            arm[:, ARM_OBS[name]] = value
        wind = np.empty((n, WIND_OBS_DIM))
        goal = ee_pos + [0.0, 0.0, GOAL_ABOVE_EE_M]
        for name, value in (("goal_delta", goal - self.drone_pos), ("drone_lin_vel", self.drone_vel),
                            ("drone_ang_vel", self.drone_angvel), ("drone_quat", self.drone_quat),
                            ("ee_pos", ee_pos), ("mean_wind", self.wind.mean_wind)):
            wind[:, WIND_OBS[name]] = value
        return {"drone": drone, "arm": arm, "wind": wind}

    def keep_arms_awake(self):
        """Switch sleeping off for every arm (module docstring), for the comparisons of
        ``python bench/bench_env.py --compare-awake`` and ``python -m experiments.sleeping_arms``."""
        for arm in self.arm_ids:
            p.changeDynamics(arm, -1, activationState=p.ACTIVATION_STATE_WAKE_UP | p.ACTIVATION_STATE_DISABLE_SLEEPING,
                             physicsClientId=self.client)

    def close(self):
        if p.isConnected(self.client):
            p.disconnect(self.client)
