"""The ParallelEnv in TorchRL (``PettingZooWrapper``) and ``examples/torchrl_mappo.py``, in real PyBullet."""

import os
import subprocess
import sys
import warnings

import numpy as np
import pytest
import torch

import pettingzoo_env as pz
from scripted import scripted_policy

torchrl_pz = pytest.importorskip("torchrl.envs.libs.pettingzoo")
from torchrl.envs.utils import check_env_specs  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXAMPLE = os.path.join(ROOT, "examples", "torchrl_mappo.py")
sys.path.insert(0, os.path.dirname(EXAMPLE))
import torchrl_mappo  # noqa: E402


def wrapped(seed, **kwargs):
    with warnings.catch_warnings():  # TorchRL names the PettingZoo version its own tests use
        warnings.simplefilter("ignore", UserWarning)
        return torchrl_pz.PettingZooWrapper(pz.parallel_env(wind_acts="decisions", **kwargs), use_mask=True,
                                            return_state=True, seed=seed)


def test_torchrl_collects_success_crash_and_time_out_and_the_wind_only_at_its_decisions():
    """500 frames of the noisy scripted controller at stage 3 (seed 3: an episode of each
    outcome) through TorchRL: the infos carry the outcomes, the wind's mask its decisions, and
    its reward arrives only where it is asked again or the episode ends."""
    env = wrapped(3)
    try:
        check_env_specs(env)
        env.set_seed(3)  # the episodes after check_env_specs' own: reset(seed=3), then the rollout's reset()
        rng = np.random.default_rng(3)

        def policy(td):
            act = scripted_policy({a: td[a, "observation"].numpy().astype(float) for a in ("drone", "arm")})
            for group in env.group_map:
                td[group, "action"] = torch.as_tensor(act[group] + rng.normal(0.0, 0.3, act[group].shape),
                                                      dtype=torch.float32)
            return td

        td = env.rollout(500, policy, break_when_any_done=False)
    finally:
        env.close()
    assert env.group_map == {"drone": ["drone"], "arm": ["arm"], "wind": ["wind"]}
    info = td["next", "drone", "info"]
    done = td["next", "done"].reshape(-1)
    assert all(info[k].reshape(-1)[done].sum() >= 1 for k in ("success", "crash", "timeout"))
    assert (info["success"] + info["crash"] + info["timeout"]).reshape(-1).eq(done.float()).all()
    assert td["state"].shape == (500, 62) and td["wind", "info", "team_state"].shape == (500, 1, 21)
    acts = td["wind", "mask"].reshape(-1)
    starts = torch.cat([torch.tensor([0]), torch.nonzero(done[:-1]).flatten() + 1])  # each episode's first frame
    since = torch.arange(500) - starts[torch.searchsorted(starts, torch.arange(500), right=True) - 1]
    assert torch.equal(acts, since % 25 == 0)
    paid = td["next", "wind", "reward"].reshape(-1) != 0
    assert paid.any() and not (paid & ~(td["next", "wind", "mask"].reshape(-1) | done)).any()

    decisions = torchrl_mappo.wind_decisions(td)
    assert len(decisions) in (acts.sum() - 1, acts.sum())  # the last hold may run past the frames
    # every paid reward is one decision's: a hold that runs past the frames was paid nothing yet
    assert torch.allclose(decisions["next", "wind", "reward"].sum(), td["next", "wind", "reward"].sum())
    assert torch.equal(decisions["wind", "observation"], td["wind", "observation"][acts][:len(decisions)])


def test_the_mappo_example_trains_from_another_directory_and_rejects_a_bad_flag(tmp_path):
    """Two batches of 50 frames at stage 2 (the wind blows and learns) from a directory that is
    not the repository's: a line per batch, then the summary."""
    run = lambda *flags: subprocess.run([sys.executable, EXAMPLE, *flags], cwd=tmp_path,  # noqa: E731
                                        capture_output=True, text=True, timeout=120)
    out = run("--frames", "100", "--frames-per-batch", "50", "--minibatch", "50", "--epochs", "1", "--stage", "2")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].split() == ["frames", "episodes", "success", "crash", "timeout", "return_A", "fps"]
    assert [line.split()[0] for line in lines[1:3]] == ["50", "100"]
    assert lines[3].startswith("100 frames in") and "Team A's return" in lines[3]
    bad = run("--wind", "sometimes")
    assert bad.returncode == 2 and "--wind must be one of learn, zero" in bad.stderr
    assert "--minutes" in run("--help").stdout
