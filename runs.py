"""A run folder on disk, read and written in one place.

``python harlac.py train`` writes a run folder; ``eval``, ``reproduce``, ``play`` and the
figures read it. What it holds:

| file                         | written by            | holds |
|------------------------------|-----------------------|-------|
| ``config.json``              | ``train``             | the run's ``config.TrainConfig`` |
| ``progress.csv``             | ``train``             | one row per iteration (docs/implementation.md, glossary); floats to 6 significant digits |
| ``transitions.csv``          | ``train``             | every stage change (batch, env_step, from_stage, to_stage, r_bar) |
| ``exposure.csv``             | ``train``             | Sec. 5.1 exposure histograms per stage |
| ``checkpoint.pt``            | ``train``             | while unfinished: everything ``--resume`` needs; once finished: the policy only |
| ``checkpoint_stage<k>_step<n>.pt`` | ``train``       | the policy as it entered stage k (policy only) |
| ``snapshot_step<n>.pt``      | ``train``             | the actors every ``snapshot_every`` env steps of stage 3 (``actors_only``) |
| ``eval.csv``, ``eval_exposure.csv`` | ``eval``       | Sec. 4.3 rates per sea state |
| ``sweep.csv``                | ``sweep``             | rates over the sigma x V_max grid |
| ``heldout.csv``              | ``eval --wind``       | rates under the held-out winds (``heldout.py``) |

Results are never silently replaced: ``eval``, ``sweep`` and ``play`` refuse to write over a
file that holds results of other conditions than the ones they would write again (other sea
states, episodes, grid points, runs or checkpoint) unless given ``--overwrite``
(``other_conditions``, ``refuse_replacing``); for a committed file or run folder (git tracks
it) they name another ``--out`` or a copy of the run instead (``replacing_advice``). They
refuse rather than merge because each of their files is one measurement of one checkpoint:
``eval_exposure.csv``'s histograms cannot be split by checkpoint, and a figure or a summary
reading the file counts every row in it.

A finished run keeps a policy-only checkpoint (``policy_only``): the actors, critics and
their normalisers, the curriculum and the counters, without the optimisers' state, which
is most of a full checkpoint's size and is needed only to continue training.
"""

import csv
import dataclasses
import glob
import json
import os
import pickle
import subprocess
import zipfile

import numpy as np

from config import (
    actor_inputs,
    critic_dims,
    team_a_agents,
    team_b_agents,
    team_happo,
    train_config_from_json,
    wind_members,
)

CSV_DIGITS = 6  # significant digits of the floats in progress.csv and transitions.csv
RUN_FILES = ("config.json", "progress.csv", "transitions.csv", "exposure.csv", "checkpoint.pt")
POLICY_ONLY = "policy_only"  # key of a policy-only checkpoint
ACTORS_ONLY = "actors_only"  # key of a snapshot: the actors alone


# ----------------------------------------------------------------- CSV files
def format_value(v):
    """A CSV cell: floats to ``CSV_DIGITS`` significant digits, everything else as it is."""
    return f"{v:.{CSV_DIGITS}g}" if isinstance(v, (float, np.floating)) else v


def append_csv(path, keys, row):
    """Append one row (a dict; missing keys are empty) to a CSV, with a header if it is new."""
    new = not os.path.exists(path)
    with open(path, "a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=keys)
        if new:
            writer.writeheader()
        writer.writerow({k: format_value(row.get(k, "")) for k in keys})


def truncate_csv(path, keep):
    """Keep only the rows for which ``keep(row)`` holds (a resumed run repeats none of the
    rows after its last checkpoint); returns the rows kept."""
    if not os.path.exists(path):
        return []
    with open(path) as f:
        reader = csv.DictReader(f)
        rows, fields = list(reader), reader.fieldnames  # the header, even when no row follows it
    kept = [r for r in rows if keep(r)]
    with open(path, "w", newline="") as f:
        if fields:
            writer = csv.DictWriter(f, fieldnames=fields)
            writer.writeheader()
            writer.writerows(kept)
    return kept


def other_conditions(path, condition, wanted):
    """The conditions (``condition(row)``, a short text) of the rows of the CSV at ``path`` that
    are not among ``wanted``: what writing ``wanted`` in its place would lose (none where the file
    is missing)."""
    if not os.path.exists(path):
        return []
    return sorted({condition(r) for r in read_csv(path)} - set(wanted))


def refuse_replacing(path, lost, flag="--out"):
    """A one-line FileExistsError naming ``flag`` (and --overwrite, ``replacing_advice``) where
    ``lost`` (of ``other_conditions``) holds anything."""
    if lost:
        more = f" and {len(lost) - 1} more" if len(lost) > 1 else ""
        raise FileExistsError(f"{path} holds results of other conditions ({lost[0]}{more})"
                              + replacing_advice(path, flag))


def committed(path):
    """Whether git tracks ``path`` (an existing file, or a folder with a tracked file in it):
    committed results. False outside a git checkout, or without git."""
    folder, spec = (path, ".") if os.path.isdir(path) else (os.path.dirname(path) or ".", os.path.basename(path))
    try:
        done = subprocess.run(["git", "ls-files", "--", spec], cwd=folder, capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return False
    return done.returncode == 0 and bool(done.stdout.strip())


def replacing_advice(path, flag):
    """The end of a refusal to write over ``path``: another ``flag``, or --overwrite; for a
    committed path never --overwrite, but another ``flag`` or a copy of its run folder."""
    if not committed(path):
        return f": give another {flag}, or --overwrite to replace it."
    run = path if os.path.isdir(path) else os.path.dirname(path) or "."
    copy = f", or work on a copy of the run (cp -r {run} runs/mine)" if os.path.isfile(
        os.path.join(run, "config.json")) else ""
    return f"; git tracks it (committed results): give another {flag}{copy}."


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def write_csv(path, keys, rows):
    """Write rows (dicts) as CSV with the columns ``keys``: eval.csv, summary.csv. Atomically (a
    temporary file, then a rename), so that a process stopped while it writes leaves the old
    file whole."""
    with open(path + ".tmp", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=keys)
        writer.writeheader()
        writer.writerows(rows)
    os.replace(path + ".tmp", path)


# ----------------------------------------------------------------- config.json
def config_to_json(cfg):
    return json.dumps(dataclasses.asdict(cfg), indent=2, sort_keys=True)


def write_config(cfg):
    with open(os.path.join(cfg.out, "config.json"), "w") as f:
        f.write(config_to_json(cfg))


def read_config_dict(run_dir):
    """A run folder's config.json as a dict; a missing or unreadable file is a clear error."""
    path = os.path.join(run_dir, "config.json")
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path} is missing: is {run_dir} a run folder of `harlac.py train`?")
    try:
        with open(path) as f:
            d = json.load(f)
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{path} is not valid JSON ({e}).") from None
    if not isinstance(d, dict):
        raise ValueError(f"{path} must hold a JSON object of the run's settings.")
    return d


def read_config(run_dir):
    """A run folder's config.json as a ``TrainConfig``, its old keys read as they were meant."""
    return train_config_from_json(read_config_dict(run_dir), os.path.join(run_dir, "config.json"))


# ----------------------------------------------------------------- checkpoints
def save_checkpoint(state, path):
    """Write a checkpoint atomically: a temporary file, then a rename."""
    import torch  # here, not at the top: the commands' --help and reproduce's planning of CSV files need no torch

    torch.save(state, path + ".tmp")
    os.replace(path + ".tmp", path)
    return path


def load_checkpoint(path):
    """The dict in a checkpoint; a missing, truncated or corrupt file is a one-line error."""
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path} is missing: is its folder a run folder of `harlac.py train`?")
    import torch

    try:
        state = torch.load(path, weights_only=True)
    except (RuntimeError, EOFError, pickle.UnpicklingError, zipfile.BadZipFile, ValueError) as e:
        first = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise ValueError(f"{path} is not a readable checkpoint (truncated or corrupt? {first}).") from None
    if not isinstance(state, dict) or "env_step" not in state:
        raise ValueError(f"{path} is not a checkpoint of `harlac.py train` (no env_step in it).")
    return state


def policy_only(state):
    """A checkpoint's state without the optimisers' state: what a finished run keeps."""
    teams = {k: {name: v for name, v in team.items() if not name.startswith("opt_")}
             for k, team in state["teams"].items()}
    return {**state, "teams": teams, POLICY_ONLY: True}


def actors_only(state):
    """A checkpoint's state with the teams' actors alone (no critics, no optimisers): a
    stage-3 snapshot, enough to play or attack the policy as it was then."""
    teams = {k: {name: v for name, v in team.items() if name.startswith("actor_")}
             for k, team in state["teams"].items()}
    kept = {k: state[k] for k in ("stage", "sigma", "authority", "iteration", "env_step") if k in state}
    return {**kept, "teams": teams,
            POLICY_ONLY: True, ACTORS_ONLY: True}


def snapshots(run):
    """A run's stage-3 snapshot files (``snapshot_step<n>.pt``), by step."""
    found = glob.glob(os.path.join(run, "snapshot_step*.pt"))
    return sorted(found, key=snapshot_step)


def snapshot_step(path):
    """The env step of a ``snapshot_step<n>.pt`` file: n."""
    return int(os.path.basename(path)[len("snapshot_step"):-len(".pt")])


def trained_steps(run):
    """Env steps in a run's checkpoint.pt (0 if there is none)."""
    path = os.path.join(run, "checkpoint.pt")
    return int(load_checkpoint(path)["env_step"]) if os.path.exists(path) else 0


def prepare_run_folder(out, overwrite):
    """Make the run folder of a fresh run. One that already holds a run is an error (so that
    a finished run is never appended to or overwritten by accident) unless ``overwrite``,
    which deletes that run's files first."""
    os.makedirs(out, exist_ok=True)
    old = [f for f in os.listdir(out) if f in RUN_FILES or (f.startswith(("checkpoint_stage", "snapshot_step")) and f.endswith(".pt"))]
    if old and not overwrite and committed(out):
        raise ValueError(f"{out} holds a committed run (git tracks it): give another --out, or copy it to train "
                         f"it on (cp -r {out} runs/mine, then --resume runs/mine).")
    if old and not overwrite:
        raise ValueError(f"{out} already holds a run ({', '.join(sorted(old))}): continue it with "
                         f"--resume {out}, or start it again with --overwrite.")
    for f in old:
        os.remove(os.path.join(out, f))


# ----------------------------------------------------------------- trained policies
def load_team(run_dir, name, checkpoint=None):
    """Team ``name`` ("A" or "B") of a run folder's checkpoint (default: its checkpoint.pt),
    built as its config.json says (actor inputs, critic sizes); returns (team, config, state)."""
    from happo import Team, load_fitting

    ckpt = checkpoint or os.path.join(run_dir, "checkpoint.pt")
    state = load_checkpoint(ckpt)
    cfg = read_config(run_dir)
    if name not in state.get("teams", {}):
        raise ValueError(f"{ckpt} has no team {name} (a {cfg.method} run has teams {', '.join(state.get('teams', {})) or 'none'}).")
    members = wind_members(cfg)
    agents = team_a_agents(cfg.drone_sees_ee_velocity) if name == "A" else team_b_agents(members)
    team = Team(name, agents, critic_dims(cfg.critic_sees_clock, members)[name], team_happo(cfg, name))
    load_fitting(lambda: team.load_state_dict(state["teams"][name]), ckpt)
    return team, cfg, state


def load_policy(run_dir, deterministic=True, checkpoint=None):
    """Team A's actors from a run folder's checkpoint: a function obs -> actions.

    The actions are the actors' means (evaluation), or with ``deterministic=False`` draws
    from their Gaussians, as in training. The wind action is zero.
    """
    import torch

    team, cfg, state = load_team(run_dir, "A", checkpoint)
    ee_velocity = cfg.drone_sees_ee_velocity
    wind_dim = team_b_agents()["wind"][1]

    @torch.no_grad()
    def policy(obs):
        n = len(obs["drone"])
        actions = {"wind": np.zeros((n, wind_dim))}
        inputs = actor_inputs(obs, ee_velocity)
        for name, actor in team.actors.items():
            actions[name] = actor.sample(torch.as_tensor(inputs[name], dtype=torch.float32), deterministic).numpy()
        return actions

    policy.env_step = int(state["env_step"])  # the checkpoint's training step, for eval.csv
    return policy


def run_dir(out, method, seed):
    """The folder of one method x seed of a reproduction: OUT/<method>-seed<k>."""
    return os.path.join(out, f"{method}-seed{seed}")


def covering_rows(path, steps, key, wanted, episodes, keep=None):
    """The rows of the CSV at ``path`` (eval.csv, attack.csv, sweep.csv) for the checkpoint of
    ``steps`` env steps (its ``checkpoint_step`` column), narrowed by ``keep(row)`` (optional),
    where they hold a row of at least ``episodes`` for every key of ``wanted`` (``key(row)``
    names a row's condition); None where they do not, or the file is missing."""
    if not os.path.exists(path):
        return None
    rows = [r for r in read_csv(path) if r.get("checkpoint_step") == str(steps) and (keep is None or keep(r))]
    have = {key(r): int(r["episodes"]) for r in rows}
    return rows if all(have.get(k, 0) >= episodes for k in wanted) else None


def csv_covers(path, steps, key, wanted, episodes, keep=None):
    """Whether the CSV at ``path`` covers the checkpoint of ``steps`` env steps (``covering_rows``)."""
    return covering_rows(path, steps, key, wanted, episodes, keep) is not None


def eval_covers(run, steps, sea_states, episodes):
    """Whether the run's eval.csv evaluated its checkpoint of ``steps`` env steps (its
    current one, ``trained_steps``) at every asked sea state with at least ``episodes``."""
    return csv_covers(os.path.join(run, "eval.csv"), steps, lambda r: int(r["sea_state"]), sea_states, episodes)
