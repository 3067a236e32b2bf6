"""The README's commands leave the committed results as they are, and its examples run.

Each ``python harlac.py ...`` line of the README's bash blocks that reads or writes under
``results/`` or ``figures/`` (it names one, or writes there by default: ``reproduce`` and
``figures`` without ``--out``, ``sweep`` without ``--out``, ``eval --policy scripted``
without ``--out``) runs in a copy of the repository (its tracked files and those git does not
ignore), through ``harlac.main`` as ``python harlac.py`` calls it; then no tracked file of the
copy may differ from before, and no new file may sit under ``results/`` or ``figures/``.
Lines that would run for minutes get flags that shorten them (``BUDGET``), and ``reproduce``
without ``--summarize-only`` (which trains whatever is missing) is run as its ``--list-jobs``:
nothing may be left to run. Every other line must write under ``runs/`` only
(``test_the_other_readme_commands_write_under_runs``); a GUI line is not run.
"""

import glob
import hashlib
import os
import re
import runpy
import shlex
import shutil
import subprocess
import sys

import pytest

import harlac
from test_readme_outputs import refused_commands

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHIPPED = ("results/", "figures/")
DEFAULT_SHIPPED = ("reproduce", "figures", "sweep")  # commands whose default --out is under results/ or figures/
# A README line of these commands runs in seconds with these flags added (the last flag given wins).
BUDGET = {"eval": ["--episodes", "16", "--num-envs", "16"],
          "attack": ["--steps", "2048", "--episodes", "16", "--num-envs", "16", "--no-progress"],
          "sweep": ["--sigma", "7", "--v-max", "13", "--episodes", "16", "--num-envs", "16"]}


def readme_commands():
    """Every ``python harlac.py`` line of the README's bash blocks, as argv after harlac.py."""
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as f:
        blocks = re.findall(r"^```bash\n(.*?)^```", f.read(), flags=re.M | re.S)
    lines = [line.strip() for b in blocks for line in b.splitlines() if line.strip().startswith("python harlac.py ")]
    return [shlex.split(line.split("|")[0].split(">")[0])[2:] for line in lines]


def writes_shipped(argv):
    """Whether a command names results/ or figures/, or writes there by default."""
    if any(a.startswith(SHIPPED) for a in argv):
        return True
    no_out = "--out" not in argv
    return no_out and (argv[0] in DEFAULT_SHIPPED or (argv[0] == "eval" and "scripted" in argv)) \
        and "--list-jobs" not in argv


def scratch_copy(dest):
    """The repository's files (tracked, and untracked ones git does not ignore) copied to dest;
    returns the tracked ones' paths."""
    def files(*extra):
        out = subprocess.run(["git", "ls-files", "-z", *extra], cwd=ROOT, capture_output=True, check=True).stdout
        return [f for f in out.decode().split("\0") if f and os.path.isfile(os.path.join(ROOT, f))]

    for f in files("--cached", "--others", "--exclude-standard"):
        os.makedirs(os.path.dirname(os.path.join(dest, f)), exist_ok=True)
        shutil.copy2(os.path.join(ROOT, f), os.path.join(dest, f))
    return files()


def digests(root, paths):
    return {p: hashlib.sha1(open(os.path.join(root, p), "rb").read()).hexdigest() for p in paths}


def under_shipped(root):
    return {os.path.relpath(os.path.join(d, f), root) for top in SHIPPED for d, _, fs in os.walk(os.path.join(root, top))
            for f in fs if "__pycache__" not in d}


def run(argv):
    """harlac.main(argv) as ``python harlac.py`` runs it, globs expanded as a shell would: the
    exit status (a SystemExit's code included)."""
    argv = [m for a in argv for m in (sorted(glob.glob(a)) or [a] if "*" in a else [a])]
    try:
        return harlac.main(argv)
    except SystemExit as e:
        return e.code


@pytest.mark.slow  # about 40 s: the figures twice, an attack, a sweep, evals and a GIF
def test_readme_commands_on_the_committed_results_change_no_tracked_file(tmp_path, monkeypatch, capsys):
    clone = tmp_path / "clone"
    tracked = scratch_copy(clone)
    before, files_before = digests(clone, tracked), under_shipped(clone)
    monkeypatch.chdir(clone)
    ran, refused = [], refused_commands()
    for argv in map(list, dict.fromkeys(map(tuple, readme_commands()))):  # each distinct line once
        if not writes_shipped(argv) or "--gui" in argv:
            continue
        if argv[0] == "reproduce" and "--summarize-only" not in argv:
            assert run(argv + ["--list-jobs"]) == 0
            assert "0 of 25 jobs listed" in capsys.readouterr().err, f"`{shlex.join(argv)}` would train or attack"
        elif shlex.join(["python", "harlac.py", *argv]) in refused:  # the README shows its refusal
            assert run(argv) == 1, f"`{shlex.join(argv)}` was not refused"
        else:
            assert run(argv + BUDGET.get(argv[0], [])) == 0, f"`{shlex.join(argv)}`: {capsys.readouterr().err[-300:]}"
        ran.append(argv[0])
    assert {"eval", "attack", "sweep", "figures", "play", "reproduce"} <= set(ran), ran
    changed = [p for p, d in digests(clone, tracked).items() if d != before[p]]
    assert not changed, f"README commands changed tracked files: {changed}"
    assert under_shipped(clone) == files_before, sorted(under_shipped(clone) - files_before)
    # what the README says of a command without --out on the committed run
    for argv, flag in ((["eval", "results/harl-ac-seed0", "--episodes", "64", "--sea-states", "4"], "--out"),
                       (["sweep", "results/harl-ac-seed0"], "--out"),
                       (["play", "results/harl-ac-seed0", "--gif", "figures/play.gif"], "--gif")):
        assert run(argv) == 1
        assert f"give another {flag}, or --overwrite" in capsys.readouterr().err
    assert digests(clone, tracked) == before


def test_the_other_readme_commands_write_under_runs():
    """A line not run above writes only under runs/: its --out, --resume and run folders are
    there, or it is train with its default run folder runs/<method>-seed<k>."""
    others = [a for a in readme_commands() if not writes_shipped(a)]
    assert len(others) >= 10
    for argv in others:
        paths = [a for a in argv[1:] if not a.startswith("-") and ("/" in a or a.startswith("runs"))]
        if argv[0] in ("attack", "sweep") or (argv[0] == "eval" and "scripted" not in argv):
            paths.append(argv[argv.index("--out") + 1] if "--out" in argv else argv[1])  # default: the run folder
        assert all(p.startswith("runs/") for p in paths), f"`{shlex.join(argv)}` names {paths}"


def test_the_examples_run_from_the_repository_root(capsys, monkeypatch):
    """The README's env snippet is examples/step_env.py's (its lines are the file's; what the file
    prints is checked against the README's block in tests/test_readme_outputs.py), and
    examples/replay_team_a.py replays a committed Team A."""
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as f:
        readme = f.read()
    snippet = readme.split("## Making an environment and stepping it", 1)[1].split("```python\n", 1)[1].split("```")[0]
    with open(os.path.join(ROOT, "examples", "step_env.py"), encoding="utf-8") as f:
        source = f.read()
    assert all(line.split("#")[0].strip() in source for line in snippet.splitlines())
    monkeypatch.chdir(ROOT)
    monkeypatch.setattr(sys, "argv", ["replay_team_a.py", "--sea-state", "4"])
    runpy.run_path(os.path.join(ROOT, "examples", "replay_team_a.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert re.search(r"success: +\d+ of 16", out) and "20,004,864 env steps" in out
