"""Every benchmark under bench/ runs on its smallest budget and prints its figures.

What the figures are is the benchmarks' business (they are run by hand, on a quiet machine):
here each script runs as a user runs it, in a fresh process, on a budget of seconds, and must
exit 0 and print each of its figure lines with a number in it.
"""

import glob
import os
import re
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NUMBER = r"[\d,]+(\.\d+)?"
# script -> (its smallest budget, the lines it must print: each a pattern with its figures)
BENCHES = {
    "bench_cli.py": (["--runs", "1", "--no-heavy"],
                     [rf"\(bare python\) +{NUMBER}", rf"harlac.py train --help +{NUMBER}",
                      rf"harlac.py reproduce --help +{NUMBER}", rf"harlac.py eval x --sea-states 6 +{NUMBER}"]),
    "bench_env.py": (["--steps", "5", "--sizes", "4", "--compare-awake"],
                     [rf"^ +4 +{NUMBER} +{NUMBER} +{NUMBER} += +{NUMBER} \+ +{NUMBER} \+ +{NUMBER}$",
                      rf"^ +4 +{NUMBER}x$"]),
    "bench_scene_layout.py": (["--steps", "2", "--sizes", "4", "--groups", "4", "--clients", "2"],
                              [rf"^ +4 +4 +{NUMBER} +{NUMBER} +{NUMBER} +{NUMBER}$", rf"^ +4 +2 +{NUMBER} +{NUMBER}$",
                               rf"^ +4 +welded\+merged +{NUMBER} +{NUMBER}$"]),
    "bench_torchrl.py": (["--num-envs", "4", "--steps", "5", "--repeats", "1", "--pettingzoo-steps", "5"],
                         [rf"^{name} +{NUMBER} +{NUMBER} +{NUMBER}$" for name in
                          ("CatchEnv.step", "rollout", "collector", "PettingZooWrapper")]),
    "bench_train.py": (["--stage", "3", "--num-envs", "4", "--rollout-steps", "32", "--iterations", "1",
                        "--repeats", "1"],
                       [r"method harl-ac, stage 3", rf"rollout +{NUMBER} ms/iter +env steps alone +{NUMBER} ms",
                        rf"update +{NUMBER} ms/iter +bare torch ref +{NUMBER} ms +update / ref +{NUMBER}",
                        rf"share of the ceiling +{NUMBER}%", rf"the actors' bare arithmetic alone {NUMBER}",
                        rf"factor M forward {NUMBER}", rf"HAPPO's own arithmetic .* the update's {NUMBER} ms"]),
    "bench_wind_learner.py": (["--num-envs", "4", "--rollout-steps", "32", "--iterations", "1", "--repeats", "1"],
                              [rf"members=1 \(the paper's\) +{NUMBER} s/iteration",
                               rf"members=3 +{NUMBER} s/iteration \(range {NUMBER}-{NUMBER}\) +ratio to members=1 "
                               rf"{NUMBER}"]),
}


def test_every_bench_has_a_budget_here():
    assert sorted(os.path.basename(p) for p in glob.glob(os.path.join(ROOT, "bench", "*.py"))) == sorted(BENCHES)


@pytest.mark.parametrize("script", sorted(BENCHES))
def test_the_bench_runs_on_its_smallest_budget_and_prints_its_figures(script):
    argv, lines = BENCHES[script]
    done = subprocess.run([sys.executable, os.path.join("bench", script), *argv], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-600:]
    for pattern in lines:
        assert re.search(pattern, done.stdout, flags=re.M), f"{script}: no line like {pattern!r} in\n{done.stdout}"


def test_the_wind_floor_draws_the_populations_noise_and_computes_nothing():
    """``bench_train.py --wind-floor``: zeros for the rows, and the random stream left where the
    population's ``sample_rows`` leaves it, so every actor after it draws what it would."""
    import importlib.util
    import numpy as np
    import torch
    import population
    from hyperparameters import HAPPOConfig
    spec = importlib.util.spec_from_file_location("bench_train", os.path.join(ROOT, "bench", "bench_train.py"))
    bench_train = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench_train)
    actor = population.make_actor(22, 3, HAPPOConfig(members=3))
    obs, rows = torch.cat([torch.randn(64, 19), torch.eye(3).repeat(22, 1)[:64]], dim=1), np.array([2, 9, 40])
    torch.manual_seed(0)
    actor.sample_rows(obs, rows)
    after_kit = torch.randn(4)
    torch.manual_seed(0)
    floor = bench_train.wind_floor(actor, obs, rows)
    assert torch.equal(floor, torch.zeros(3, 3)) and torch.equal(torch.randn(4), after_kit)
