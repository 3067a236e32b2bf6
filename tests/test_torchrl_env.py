"""The batched catch task in TorchRL (``torchrl_env.py``) and ``examples/torchrl_mappo_batched.py``,
in real PyBullet on a few scenes."""

import os
import subprocess
import sys

import numpy as np
import pytest
import torch

import catch_env as ce
from config import critic_obs

pytest.importorskip("torchrl")
from tensordict import TensorDict  # noqa: E402
from torchrl.envs import EnvBase  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

import torchrl_env as te  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXAMPLE = os.path.join(ROOT, "examples", "torchrl_mappo_batched.py")
N = 4


@pytest.fixture
def make():
    made = []

    def make(**kwargs):
        made.append(te.CatchTorchEnv(**{"num_envs": N, **kwargs}))
        return made[-1]

    yield make
    for env in made:
        env.close()


def mixed_actions(method, steps, seed=0):
    """Per step, every agent's action (N, d): hover (zeros) in envs 0-1, uniform draws in [-1, 1]
    in envs 2-3 (float32, as a TorchRL policy sends them): episodes that succeed, crash and time out."""
    rng = np.random.default_rng(seed)
    agents = ("drone", "arm", "wind") if method == "harl-ac" else ("drone", "arm")
    active = np.array([0.0, 0.0, 1.0, 1.0])[:, None]
    return [{g: (rng.uniform(-1.0, 1.0, (N, ce.ACT_DIMS[g])) * active).astype(np.float32) for g in agents}
            for _ in range(steps)]


def played(env, actions):
    """``env.rollout`` of ``actions`` (TorchRL's step_and_maybe_reset: each ended env reset through
    the "_reset" mask), (N, T)."""
    it = iter(actions)

    def policy(td):
        for g, a in next(it).items():
            td[g, "action"] = torch.from_numpy(a).view(N, 1, -1)
        return td

    return env.rollout(len(actions), policy, break_when_any_done=False)


# ----------------------------------------------------------------- specs and groups
@pytest.mark.parametrize("method, stage", [("harl-ac", 3), ("dr", 0)])
def test_torchrls_spec_check_passes_with_a_group_per_agent(make, method, stage):
    env = make(method=method, stage=stage)
    check_env_specs(env)
    wind = method == "harl-ac"
    assert env.group_map == {g: [g] for g in ("drone", "arm") + (("wind",) if wind else ())}
    td = env.rollout(3)
    assert td.batch_size == (N, 3) and td["drone"].batch_size == (N, 3, 1)
    assert td["drone", "observation"].shape == (N, 3, 1, 23) and td["arm", "action"].shape == (N, 3, 1, 6)
    assert td["next", "arm", "reward"].shape == (N, 3, 1, 1) and td["next", "done"].shape == (N, 3, 1)
    assert td["state"].shape == (N, 3, 62) and td["next", "info", "crash_cause"].dtype == torch.int64
    assert ("wind", "state") in td.keys(True) and ("info", "wind_decides") in td.keys(True) if wind else (
        "wind" not in td.keys() and ("info", "wind_decides") not in td.keys(True))


# ----------------------------------------------------------------- parity with CatchEnv
@pytest.mark.parametrize("method, stage, steps", [("dr", 0, 260), ("harl-ac", 3, 120)])
def test_the_same_seed_and_actions_give_what_catch_env_gives_through_resets(make, method, stage, steps):
    """Observations, team rewards, outcomes, ends, team states and the wind's decisions, frame by
    frame: a step's ``next`` is what CatchEnv's step gave before its auto-reset (``final_obs``),
    the next frame's root what it gave after (the first obs of the new episode)."""
    actions = mixed_actions(method, steps)
    td = played(make(method=method, stage=stage, seed=1, wind_decision_steps=25), actions)
    env = ce.CatchEnv(N, stage=stage, method=method, seed=1, wind_decision_steps=25)
    try:
        obs, ended = env.reset(), []
        for t, a in enumerate(actions):
            frame, nxt = td[:, t], td[:, t]["next"]
            f32 = lambda x: torch.from_numpy(np.asarray(x, dtype=np.float32))  # noqa: E731
            clock = env.episode_clock()
            if method == "harl-ac":
                assert torch.equal(frame["info", "wind_decides"].view(-1), torch.from_numpy(env.wind.decides()))
            obs_after, rewards, terminated, truncated, info = env.step({g: v.astype(float) for g, v in a.items()})
            states, final_states = critic_obs(obs, clock), critic_obs(info["final_obs"], info["final_clock"])
            assert torch.equal(frame["state"], f32(states["A"])) and torch.equal(nxt["state"], f32(final_states["A"]))
            for g in a:
                assert torch.equal(frame[g, "observation"].view(N, -1), f32(obs[g])), (t, g)
                assert torch.equal(nxt[g, "observation"].view(N, -1), f32(info["final_obs"][g])), (t, g)
                assert torch.equal(nxt[g, "reward"].view(-1), f32(rewards[te.TEAM[g]])), (t, g)
            if method == "harl-ac":
                assert torch.equal(nxt["wind", "state"].view(N, -1), f32(final_states["B"]))
            for k in te.OUTCOMES + ("crash_cause",):
                assert torch.equal(nxt["info", k].view(-1), torch.from_numpy(info[k])), (t, k)
            assert torch.equal(nxt["terminated"].view(-1), torch.from_numpy(terminated))
            assert torch.equal(nxt["truncated"].view(-1), torch.from_numpy(truncated))
            assert torch.equal(nxt["done"].view(-1), torch.from_numpy(terminated | truncated))
            ended += [k for k in ("success", "crash", "timeout") for _ in np.flatnonzero(info[k])]
            obs = obs_after
    finally:
        env.close()
    assert len(ended) >= 3 and (method != "dr" or set(ended) == {"success", "crash", "timeout"}), ended


def test_torchrls_own_partial_reset_gives_the_same_frames_as_the_envs_merge(make):
    """``maybe_reset`` merges a reset with one ``update``; TorchRL's ``EnvBase.maybe_reset`` (a
    masked ``where`` over every entry) gives the same frames."""
    actions = mixed_actions("dr", 200)
    fast = played(make(method="dr", stage=0, seed=1), actions)
    env = make(method="dr", stage=0, seed=1)
    env.maybe_reset = lambda td: EnvBase.maybe_reset(env, td)
    generic = played(env, actions)
    assert fast["next", "done"].sum() >= 2
    assert (fast == generic).all()


def test_a_reset_mask_on_a_running_episode_starts_a_new_one_there_alone(make):
    env = make(method="harl-ac", stage=1, seed=0)
    td = env.reset()
    for _ in range(10):
        td["drone", "action"], td["arm", "action"] = torch.zeros(N, 1, 4), torch.zeros(N, 1, 6)
        td["wind", "action"] = torch.zeros(N, 1, 3)
        _, td = env.step_and_maybe_reset(td)
    before = td.clone()
    mask = torch.tensor([[False], [True], [False], [False]])
    after = env.reset(TensorDict({"_reset": mask, **before.clone().exclude("_reset")}, batch_size=[N]))
    clock = after["state"][:, -2]  # elapsed steps / 250
    assert clock[1] == 0 and (clock[[0, 2, 3]] == 10 / 250).all()
    assert torch.equal(after["drone", "observation"][[0, 2, 3]], before["drone", "observation"][[0, 2, 3]])
    assert not torch.equal(after["drone", "observation"][1], before["drone", "observation"][1])
    assert after["info", "wind_decides"][1].item()


def test_set_seed_restarts_catch_envs_random_stream(make):
    env = make(method="harl-ac", stage=3)
    actions = mixed_actions("harl-ac", 30)
    runs = []
    for _ in range(2):
        env.set_seed(7)
        runs.append(played(env, actions))
    assert (runs[0] == runs[1]).all()
    assert not torch.equal(runs[0]["drone", "observation"], played(env, actions)["drone", "observation"])


# ----------------------------------------------------------------- bad input
@pytest.mark.parametrize("group, action, error, match", [
    ("arm", torch.zeros(N, 1, 5), ValueError, r"the action of group 'arm' has shape \(4, 1, 5\); expected \(4, 1, 6\)"),
    ("drone", torch.full((N, 1, 4), float("nan")), ValueError, r"the action of group 'drone' is not finite in env"),
    ("wind", None, KeyError, r"no \('wind', 'action'\) entry"),
])
def test_a_bad_action_is_a_one_line_error_naming_its_group(make, group, action, error, match):
    env = make(method="harl-ac", stage=0)
    td = env.reset().update(env.full_action_spec.zero())
    if action is None:
        del td[group, "action"]
    else:
        td[group, "action"] = action
    with pytest.raises(error, match=match) as raised:
        env.step(td)
    assert "\n" not in str(raised.value)


def test_bad_arguments_are_one_line_errors(make):
    with pytest.raises(ValueError, match="method 'baseline-ss4' plays stage 3 at sigma 4"):
        make(method="baseline-ss4", stage=2)
    with pytest.raises(ValueError, match="num_envs must be a positive int"):
        make(num_envs=0)
    with pytest.raises(ValueError, match="sigma must be a finite Dryden intensity"):
        make(sigma=float("inf"))
    assert make(method="baseline-ss4").sigma == 4.0


# ----------------------------------------------------------------- the docs and the MAPPO example
def test_the_docs_example_runs_as_printed():
    import test_pettingzoo_env  # its runner of a docs section's one code block, checked against its print's comment

    test_pettingzoo_env.test_the_docs_examples_run_as_printed("docs/ecosystem.md",
                                                              "### The batched env: torchrl_env.CatchTorchEnv")



def test_the_batched_mappo_example_trains_from_another_directory_and_rejects_a_bad_flag(tmp_path):
    """Two iterations of 4 envs x 32 steps at stage 1 (the drone and the arm learn) from a
    directory that is not the repository's: a line per iteration, then the summary."""
    run = lambda *flags: subprocess.run([sys.executable, EXAMPLE, *flags], cwd=tmp_path,  # noqa: E731
                                        capture_output=True, text=True, timeout=300)
    out = run("--frames", "256", "--num-envs", "4", "--rollout-steps", "32", "--epochs", "1", "--stage", "1")
    assert out.returncode == 0, out.stderr[-2000:]
    lines = out.stdout.splitlines()
    assert lines[0].split() == ["iter", "frames", "episodes", "succ", "crash", "tmout", "r_A", "frames/s"]
    assert [line.split()[:2] for line in lines[1:3]] == [["1", "128"], ["2", "256"]]
    assert lines[3].startswith("256 frames in") and "success" in lines[3]
    bad = run("--stage", "4")
    assert bad.returncode == 2 and "--stage must be a curriculum stage 0-3" in bad.stderr
    assert "--minutes" in run("--help").stdout
