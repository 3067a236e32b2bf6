"""The catch environment, stepped in real PyBullet (Sec. 3.1, Appendix D, DESIGN 3-4)."""

import numpy as np
import pybullet as p
import pytest

import catch_env as ce
import control
import robots
import scripted
from robots import ARM_DEFAULT_Q, QUADROTOR
from wind import drag_force


def random_actions(rng, n, scale=1.0):
    return {k: rng.uniform(-scale, scale, (n, d)) for k, d in ce.ACT_DIMS.items()}


def hover(n):
    return {k: np.zeros((n, d)) for k, d in ce.ACT_DIMS.items()}


@pytest.fixture
def env_factory():
    made = []

    def make(*args, **kwargs):
        env = ce.CatchEnv(*args, **kwargs)
        made.append(env)
        return env

    yield make
    for env in made:
        env.close()


def teleport_drone(env, i, pos, quat=(0.0, 0.0, 0.0, 1.0), vel=(0.0, 0.0, 0.0)):
    """Put drone i at a position of its env frame with an attitude and a velocity."""
    p.resetBasePositionAndOrientation(env.drone_ids[i], (env.origins[i] + pos).tolist(), list(quat),
                                      physicsClientId=env.client)
    p.resetBaseVelocity(env.drone_ids[i], list(vel), [0, 0, 0], physicsClientId=env.client)
    env._read_state([i])


def place_drone(env, i, offset_from_goal, vel=(0.0, 0.0, 0.0)):
    """Teleport drone i, level, so that its capture point is at an offset from its goal."""
    ee = robots.ur10_fk(env.q[i])[0][0] + env.deck_offset[i, :3]
    capture_at = ee + [0.0, 0.0, ce.GOAL_ABOVE_EE_M] + np.asarray(offset_from_goal)
    teleport_drone(env, i, capture_at + [0.0, 0.0, QUADROTOR.capture_offset_m], vel=vel)


def rotation_vector(R):
    """Axis * angle of a rotation matrix (the matrix logarithm), for angles below pi."""
    angle = np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0))
    skew = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return skew / 2 if angle < 1e-9 else skew * angle / (2 * np.sin(angle))


# ---------------------------------------------------------------- layouts and state
def test_layout_sizes_are_design_section_3():
    assert (ce.DRONE_OBS_DIM, ce.ARM_OBS_DIM, ce.WIND_OBS_DIM) == (23, 37, 19)
    assert (ce.DRONE_ACT_DIM, ce.ARM_ACT_DIM, ce.WIND_ACT_DIM) == (4, 6, 3)


def test_layout_gives_contiguous_named_slices():
    slices, size = ce.layout(("a", 3), ("b", 1), ("c", 2))
    assert size == 6 and slices == {"a": slice(0, 3), "b": slice(3, 4), "c": slice(4, 6)}
    for table, dim in ((ce.DRONE_OBS, 23), (ce.ARM_OBS, 37), (ce.WIND_OBS, 19)):
        covered = np.concatenate([np.arange(dim)[s] for s in table.values()])
        np.testing.assert_array_equal(np.sort(covered), np.arange(dim))  # every index exactly once


def test_rate_controller_tracks_body_rates():
    """Implementation detail (catch_env docstring): tau = R (I k (w* - w_b) + w_b x I w_b);
    at the target rate only the gyroscopic term remains, and the torque's body-frame part
    is proportional to the rate error."""
    rng = np.random.default_rng(0)
    q = rng.normal(size=(16, 4))
    R = control.quat_to_matrix(q / np.linalg.norm(q, axis=1, keepdims=True))
    w_body = rng.normal(size=(16, 3))
    w_world = control.matvec(R, w_body)
    inertia = np.asarray(QUADROTOR.inertia_kgm2)
    gyro = control.matvec(R, np.cross(w_body, inertia * w_body))
    np.testing.assert_allclose(control.rate_controller(R, w_world, w_body), gyro, atol=1e-12)
    target = w_body + rng.normal(size=(16, 3))
    tau_body = control.matvec(R.transpose(0, 2, 1), control.rate_controller(R, w_world, target) - gyro)
    np.testing.assert_allclose(tau_body, inertia * QUADROTOR.rate_gain_per_s * (target - w_body), atol=1e-12)


def test_thrust_from_action_hovers_at_zero_and_saturates():
    """Implementation detail: T = m g (1 + a) clipped to [0, T_max]; a = 0 holds the weight."""
    a = np.array([-2.0, -1.0, 0.0, 0.5, 1.0, 3.0])
    weight = QUADROTOR.mass_kg * ce.GRAVITY_MPS2
    np.testing.assert_allclose(control.thrust_from_action(a), np.clip(weight * (1 + a), 0, QUADROTOR.max_thrust_n))
    assert control.thrust_from_action(np.array([0.0]))[0] == pytest.approx(weight)


def test_arm_servo_is_a_speed_limited_first_order_lag():
    """Implementation detail: q' = q + (1 - e^(-dt/tau)) (q* - q), each joint's step within
    its UR10 speed limit x dt; the returned velocity is the step over dt."""
    q = np.tile(ARM_DEFAULT_Q, (3, 1))
    targets = q + np.array([[0.01] * 6, [0.5] * 6, [-3.0] * 6])
    q_new, qd = control.arm_servo_step(q, targets)
    gain = 1 - np.exp(-ce.CONTROL_DT_S / control.ARM_SERVO_TAU_S)
    limit = np.asarray(robots.UR10_MAX_SPEED_RADPS) * ce.CONTROL_DT_S
    np.testing.assert_allclose(q_new - q, np.clip(gain * (targets - q), -limit, limit))
    np.testing.assert_allclose(q_new[0] - q[0], gain * 0.01)  # small step: the pure lag
    np.testing.assert_allclose(q_new[2] - q[2], -limit)  # large step: the speed limit
    np.testing.assert_allclose(qd, (q_new - q) / ce.CONTROL_DT_S)


@pytest.mark.parametrize("radii", [(0.3, 0.8), (0.0, 1.7)])
def test_sample_spawn_in_the_stage_range_never_below_the_goal(radii):
    """Table 1 spawn (tight 0.3-0.8 m, normal 0-1.7 m) on the upper half sphere."""
    offsets = ce.sample_spawn(np.random.default_rng(0), 4000, radii)
    r = np.linalg.norm(offsets, axis=1)
    assert r.min() >= radii[0] and r.max() <= radii[1]
    assert (offsets[:, 2] >= 0).all()
    assert abs(np.mean(r) - np.mean(radii)) < 0.02  # uniform in the range


@pytest.mark.parametrize("stage", [1, 3])
def test_every_obs_field_is_the_simulator_state_it_names(env_factory, stage):
    """Each obs field equals the PyBullet state (or the step's kinematics) it names, on the
    steps where no env ended (at least half of the 30)."""
    n, steps = 4, 30
    env = env_factory(n, stage=stage, method="harl-ac", seed=3)
    rng = np.random.default_rng(3)
    obs = env.reset()
    assert {k: v.shape for k, v in obs.items()} == {"drone": (n, 23), "arm": (n, 37), "wind": (n, 19)}
    c = env.client
    checked = 0
    for _ in range(steps):
        v_before, q_before = env.drone_vel.copy(), env.q.copy()
        ee_before = obs["arm"][:, ce.ARM_OBS["ee_pos"]].copy()
        R_before = control.quat_to_matrix(obs["arm"][:, ce.ARM_OBS["ee_quat"]])
        act = random_actions(rng, n, 0.3)
        obs, rew, term, trunc, info = env.step(act)
        if (term | trunc).any():
            continue
        checked += 1
        d, a, w = obs["drone"], obs["arm"], obs["wind"]
        for i in range(n):
            o = env.origins[i]
            pos, quat = p.getBasePositionAndOrientation(env.drone_ids[i], physicsClientId=c)
            vel, angvel = p.getBaseVelocity(env.drone_ids[i], physicsClientId=c)
            np.testing.assert_allclose(d[i, ce.DRONE_OBS["pos"]], np.array(pos) - o, atol=1e-9)
            np.testing.assert_allclose(d[i, ce.DRONE_OBS["quat"]], quat, atol=1e-12)
            np.testing.assert_allclose(d[i, ce.DRONE_OBS["lin_vel"]], vel, atol=1e-12)
            np.testing.assert_allclose(d[i, ce.DRONE_OBS["ang_vel"]], angvel, atol=1e-12)
            js = p.getJointStates(env.arm_ids[i], range(6), physicsClientId=c)
            np.testing.assert_allclose(a[i, ce.ARM_OBS["joint_pos"]], [s[0] for s in js], atol=1e-12)
            # the arm is a kinematic servo: its joint velocity is the pose change over the step
            np.testing.assert_allclose(a[i, ce.ARM_OBS["joint_vel"]],
                                       (a[i, ce.ARM_OBS["joint_pos"]] - q_before[i]) / ce.CONTROL_DT_S, atol=1e-9)
            ls = p.getLinkState(env.arm_ids[i], 6, computeLinkVelocity=1,
                                computeForwardKinematics=1, physicsClientId=c)
            ee = np.array(ls[4]) - o
            for field in (d[i, ce.DRONE_OBS["ee_pos"]], a[i, ce.ARM_OBS["ee_pos"]], w[i, ce.WIND_OBS["ee_pos"]]):
                np.testing.assert_allclose(field, ee, atol=1e-6)
            q_ee = a[i, ce.ARM_OBS["ee_quat"]]
            assert abs(abs(np.dot(q_ee, ls[5])) - 1.0) < 1e-6  # same rotation (q ~ -q)
            # the arm is kinematic in PyBullet (its link velocities are 0): the EE velocities
            # must be the motion of the EE over the step (to first order in dt)
            v_ee = a[i, ce.ARM_OBS["ee_lin_vel"]]
            assert np.linalg.norm(v_ee - (ee - ee_before[i]) / ce.CONTROL_DT_S) <= 0.1 * np.linalg.norm(v_ee) + 0.03
            R_new = np.array(p.getMatrixFromQuaternion(ls[5])).reshape(3, 3)
            w_ee = a[i, ce.ARM_OBS["ee_ang_vel"]]
            w_fd = rotation_vector(R_new @ R_before[i].T) / ce.CONTROL_DT_S
            assert np.linalg.norm(w_ee - w_fd) <= 0.1 * np.linalg.norm(w_ee) + 0.03
            np.testing.assert_allclose(a[i, ce.ARM_OBS["drone_pos"]], np.array(pos) - o, atol=1e-9)
        np.testing.assert_array_equal(d[:, ce.DRONE_OBS["prev_action"]], np.clip(act["drone"], -1, 1))
        np.testing.assert_array_equal(a[:, ce.ARM_OBS["prev_action"]], np.clip(act["arm"], -1, 1))
        np.testing.assert_array_equal(a[:, ce.ARM_OBS["wind"]], info["wind"])
        np.testing.assert_allclose(d[:, ce.DRONE_OBS["wind_force"]],
                                   drag_force(info["wind"], v_before, QUADROTOR.cda_m2))
        np.testing.assert_array_equal(w[:, ce.WIND_OBS["mean_wind"]], env.wind.mean_wind)
        goal = w[:, ce.WIND_OBS["ee_pos"]] + [0, 0, ce.GOAL_ABOVE_EE_M]
        np.testing.assert_allclose(w[:, ce.WIND_OBS["goal_delta"]], goal - d[:, ce.DRONE_OBS["pos"]])
    assert checked >= steps // 2, f"only {checked} of {steps} steps checked"


def test_ee_velocity_with_deck_motion_matches_finite_difference(env_factory):
    """In stage 3 the EE velocity adds the deck's motion: it matches the step's change of EE position
    (the deck velocity is the teleported base's over the step, so the match is first order),
    on the steps after the fifth where no env ended (at least half of them)."""
    env = env_factory(2, stage=3, method="dr", seed=4, sigma=7.0)
    obs = env.reset()
    steps, checked = 120, 0
    for k in range(steps):
        prev = obs["arm"].copy()
        obs, _, term, trunc, _ = env.step(hover(2))
        if (term | trunc).any() or k < 5:
            continue
        checked += 1
        fd = (obs["arm"][:, ce.ARM_OBS["ee_pos"]] - prev[:, ce.ARM_OBS["ee_pos"]]) / ce.CONTROL_DT_S
        np.testing.assert_allclose(obs["arm"][:, ce.ARM_OBS["ee_lin_vel"]], fd, atol=0.02)
    assert checked >= (steps - 5) // 2, f"only {checked} of {steps - 5} steps checked"
    assert np.abs(env.deck_offset).max() > 0.0


# ---------------------------------------------------------------- outcome rules
def test_hold_149_steps_is_not_success_150_is(env_factory):
    env = env_factory(1, stage=1, method="dr", seed=5)
    env.reset()
    place_drone(env, 0, (0.1, 0.0, 0.0))
    for k in range(1, 151):
        _, rew, term, trunc, info = env.step(hover(1))
        if k < 150:
            assert not info["success"][0] and not term[0], f"ended early at step {k}"
    assert info["success"][0] and term[0] and not trunc[0]
    assert info["episode_length"][0] == 150
    assert info["reward_terms"]["magnet_reward"][0] == pytest.approx(1000.0)


@pytest.mark.parametrize("speed, succeeds", [(3.1, False), (2.9, True)])
def test_speed_limit_inside_the_sphere(env_factory, speed, succeeds):
    """Inside the sphere at 3.1 m/s never counts; at 2.9 m/s it does (speed, not squared)."""
    env = env_factory(1, stage=1, method="dr", seed=6)
    env.reset()
    for _ in range(160):
        place_drone(env, 0, (0.0, 0.0, 0.0), vel=(speed, 0.0, 0.0))
        _, _, term, _, info = env.step(hover(1))
        assert not info["crash"][0]
        if term[0]:
            break
    assert bool(info["success"][0]) is succeeds


def test_leaving_bounds_is_a_crash(env_factory):
    env = env_factory(2, stage=0, method="dr", seed=7)
    env.reset()
    half = env.stage_cfg.bounds_half_m
    place_drone(env, 0, (half + 0.2, 0.0, 0.0))
    place_drone(env, 1, (0.0, 0.0, half - 0.3))
    _, rew, term, trunc, info = env.step(hover(2))
    assert info["crash"][0] and term[0] and ce.CRASH_CAUSES[info["crash_cause"][0]] == "bounds"
    assert not info["crash"][1]
    assert info["reward_terms"]["crash_penalty"][0] < 0 and info["reward_terms"]["wind_crash_bonus"][0] > 0


def test_flip_is_a_crash(env_factory):
    env = env_factory(1, stage=1, method="dr", seed=8)
    env.reset()
    place_drone(env, 0, (0.6, 0.0, 0.0))
    teleport_drone(env, 0, env.drone_pos[0].copy(), quat=p.getQuaternionFromEuler([np.pi, 0, 0]))
    _, _, term, _, info = env.step(hover(1))
    assert info["crash"][0] and ce.CRASH_CAUSES[info["crash_cause"][0]] == "flip"


def test_touching_the_forearm_is_a_crash(env_factory):
    env = env_factory(1, stage=1, method="dr", seed=9)
    env.reset()
    forearm_mid = robots.ur10_frames(ARM_DEFAULT_Q)[0, 2:4, :3, 3].mean(0)  # on link 2
    teleport_drone(env, 0, forearm_mid + [0.1, 0, 0])
    _, _, term, _, info = env.step(hover(1))
    assert info["crash"][0] and ce.CRASH_CAUSES[info["crash_cause"][0]] == "arm"


def test_an_arm_that_has_slept_collides_where_its_kinematics_put_it(env_factory):
    """The arms may sleep (catch_env's docstring): after 3 s at rest, a move of the arm must
    still move its collision shapes, so a drone on the moved forearm is an arm crash."""
    env = env_factory(1, stage=1, method="dr", seed=11)
    env.reset()
    place_drone(env, 0, (0.0, 0.0, 0.8))
    for _ in range(150):  # 3 s at rest: longer than PyBullet's 2 s before a body sleeps
        _, _, term, _, _ = env.step(hover(1))
        assert not term[0]
    old_forearm = robots.ur10_frames(env.q[0])[0, 2:4, :3, 3].mean(0)
    lift = hover(1)
    lift["arm"][0, 1] = 1.0  # shoulder lift to q_0 + 0.5 rad
    for _ in range(30):
        env.step(lift)
    forearm_mid = robots.ur10_frames(env.q[0])[0, 2:4, :3, 3].mean(0)
    assert np.linalg.norm(forearm_mid - old_forearm) > 0.3  # the forearm really moved
    teleport_drone(env, 0, forearm_mid + [0.1, 0, 0])
    _, _, term, _, info = env.step(hover(1))
    assert info["crash"][0] and ce.CRASH_CAUSES[info["crash_cause"][0]] == "arm"


def test_250_steps_is_a_timeout_and_a_truncation(env_factory):
    env = env_factory(1, stage=1, method="dr", seed=10)
    env.reset()
    place_drone(env, 0, (0.9, 0.0, 0.0))  # outside the sphere, inside the bounds: hovers
    for k in range(1, 251):
        obs, rew, term, trunc, info = env.step(hover(1))
        assert not term[0]
        assert bool(trunc[0]) is (k == 250)
    assert info["timeout"][0] and info["episode_length"][0] == 250
    assert info["reward_terms"]["wind_attrition"][0] == pytest.approx(8.0)
    # the final observation is the ended episode's; the returned one is a fresh episode
    assert not np.array_equal(info["final_obs"]["drone"], obs["drone"])
    # the clock: the ended episode's in info, the fresh episode's from the env
    np.testing.assert_array_equal(info["final_clock"], [[1.0, 0.0]])
    np.testing.assert_array_equal(env.episode_clock(), [[0.0, 0.0]])


def test_the_episode_clock_counts_steps_and_the_hold(env_factory):
    """episode_clock = (steps / 250, hold / 150): the hold counts only inside the sphere."""
    env = env_factory(1, stage=1, method="dr", seed=10)
    env.reset()
    place_drone(env, 0, (0.0, 0.0, 0.0))  # at the goal, still: inside from the first step
    for k in range(1, 11):
        env.step(hover(1))
        np.testing.assert_allclose(env.episode_clock(), [[k / 250, k / 150]])
    place_drone(env, 0, (0.9, 0.0, 0.0))  # outside: the hold breaks, the time runs on
    env.step(hover(1))
    np.testing.assert_allclose(env.episode_clock(), [[11 / 250, 0.0]])


def run_scripted(env, episodes):
    """Run the scripted controller until `episodes` episodes ended; return outcome counts."""
    obs = env.reset()
    counts = {"success": 0, "crash": 0, "timeout": 0}
    while sum(counts.values()) < episodes:
        obs, _, term, trunc, info = env.step(scripted.scripted_policy(obs))
        ended = term | trunc
        flags = np.stack([info["success"], info["crash"], info["timeout"]])
        assert np.array_equal(flags.sum(0), ended.astype(int)), "each ended episode has one outcome"
        for k in counts:
            counts[k] += int(info[k].sum())
    total = sum(counts.values())
    return {k: v / total for k, v in counts.items()}


def test_scripted_controller_solves_stage_1_and_degrades_with_sigma(env_factory):
    rates = run_scripted(env_factory(64, stage=1, method="dr", seed=11), 300)
    assert rates["success"] >= 0.9, rates
    easy = run_scripted(env_factory(64, stage=3, method="dr", seed=12, sigma=4.0), 200)["success"]
    hard = run_scripted(env_factory(64, stage=3, method="dr", seed=12, sigma=7.0), 200)["success"]
    harder = run_scripted(env_factory(64, stage=3, method="dr", seed=12, sigma=16.0), 200)["success"]
    assert easy > hard > harder, (easy, hard, harder)


# ---------------------------------------------------------------- stage gating
def test_no_wind_in_stages_0_and_1_even_with_wind_actions(env_factory):
    for stage in (0, 1):
        env = env_factory(3, stage=stage, method="harl-ac", seed=13)
        env.reset()
        for _ in range(20):
            act = hover(3)
            act["wind"][:] = 1.0
            _, _, _, _, info = env.step(act)
            assert np.array_equal(info["wind"], np.zeros((3, 3)))
    env = env_factory(3, stage=2, method="harl-ac", seed=13)
    env.reset()
    act = hover(3)
    act["wind"][:] = 1.0
    _, _, _, _, info = env.step(act)
    assert np.abs(info["wind"]).max() > 0.0


def test_no_deck_motion_before_stage_3(env_factory):
    for stage in (0, 1, 2):
        env = env_factory(2, stage=stage, method="dr", seed=14)
        env.reset()
        for _ in range(30):
            env.step(hover(2))
        for i in range(2):
            base, orn = p.getBasePositionAndOrientation(env.arm_ids[i], physicsClientId=env.client)
            assert np.array_equal(np.array(base), env.origins[i]) and orn == (0.0, 0.0, 0.0, 1.0)
        assert np.array_equal(env.deck_offset, np.zeros((2, 5)))
    env = env_factory(2, stage=3, method="dr", seed=14)
    env.reset()
    for _ in range(30):
        env.step(hover(2))
    base, _ = p.getBasePositionAndOrientation(env.arm_ids[0], physicsClientId=env.client)
    assert np.abs(np.array(base) - env.origins[0]).max() > 1e-3


def test_arm_is_frozen_upright_in_stage_0_and_moves_in_stage_1(env_factory):
    moved = {}
    for stage in (0, 1):
        env = env_factory(2, stage=stage, method="dr", seed=15)
        env.reset()
        act = hover(2)
        act["arm"][:] = 1.0
        for _ in range(40):
            env.step(act)
        moved[stage] = np.abs(env.q - ARM_DEFAULT_Q).max()
    assert moved[0] < 1e-3 and moved[1] > 0.3


# ---------------------------------------------------------------- seeding and robustness
def test_same_seed_same_trajectories(env_factory):
    rollouts = []
    for _ in range(2):
        env = env_factory(4, stage=3, method="harl-ac", seed=16)
        rng = np.random.default_rng(16)
        obs = env.reset()
        trace = [obs["drone"].copy()]
        for _ in range(250):
            obs, _, _, _, _ = env.step(random_actions(rng, 4, 0.3))
            trace.append(np.concatenate([obs["drone"], obs["arm"], obs["wind"]], axis=1))
        rollouts.append(trace)
    for a, b in zip(*rollouts):
        assert np.array_equal(a, b)


def test_nonfinite_state_resets_only_that_env(env_factory):
    env = env_factory(3, stage=1, method="dr", seed=17)
    env.reset()
    env.step(hover(3))
    p.resetBaseVelocity(env.drone_ids[1], [float("nan")] * 3, [0, 0, 0], physicsClientId=env.client)
    obs, rew, term, trunc, info = env.step(hover(3))
    assert info["nonfinite"].tolist() == [False, True, False]
    assert info["nonfinite_resets"] == 1 and term[1]
    assert not (info["success"][1] or info["crash"][1] or info["timeout"][1])
    assert all(np.isfinite(v).all() for v in obs.values()) and np.isfinite(rew["A"]).all()
    obs, _, _, _, info = env.step(hover(3))
    assert not info["nonfinite"].any()


def test_scenes_never_touch_each_other(env_factory):
    """Every contact in the client is between two bodies of one scene; contacts do occur
    (drones hit their arms and decks), so the scan has something to check."""
    env = env_factory(9, stage=3, method="dr", seed=18, sigma=16.0)
    obs = env.reset()
    contacts = 0
    for _ in range(100):
        obs, _, _, _, _ = env.step(random_actions(np.random.default_rng(0), 9))
        for cp in p.getContactPoints(physicsClientId=env.client):
            contacts += 1
            assert env.body_env[cp[1]] == env.body_env[cp[2]]
    assert contacts > 0, "no contact in 100 steps: nothing was checked"


def test_bad_actions_are_clear_errors(env_factory):
    env = env_factory(2, stage=1, method="harl-ac", seed=19)
    env.reset()
    with pytest.raises(ValueError, match="shape"):
        env.step({"drone": np.zeros((2, 3)), "arm": np.zeros((2, 6)), "wind": np.zeros((2, 3))})
    with pytest.raises(KeyError, match="wind"):
        env.step({"drone": np.zeros((2, 4)), "arm": np.zeros((2, 6))})
    with pytest.raises(ValueError, match="method"):
        ce.CatchEnv(1, method="ppo")
