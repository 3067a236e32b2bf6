"""The held-out winds' battery: Team A against winds no method trains on, into heldout.csv.

``python harlac.py eval RUN_DIR --wind FAMILY...`` (``all``: every family) plays the run's Team A
(mean actions) in the evaluation's conditions (stage 3 scenes, waves on, no adversary, seed 0)
under each family of ``heldout_winds.py`` at its battery's sea states (5 and 7: sigma 7 and
16), ``strong`` at each of its V_max: 12 conditions in all (``conditions``), into
``RUN_DIR/heldout.csv`` beside eval.csv, one row per family x condition with eval.csv's outcome
columns. The default ``--wind dr`` is the paper's evaluation, eval.csv, unchanged.

``strong`` is the DR wind under a higher V_max, played by ``sweep.play_capped``, the code of
``harlac.py sweep``'s grid: its conditions are cells of sweep.csv's sigma x V_max grid (sigma
7 and 16 at V_max 18 and 23), measured with the battery's episodes (sweep.csv: 256 a cell).

heldout.csv is one measurement (episodes counted, checkpoint, seed) of one checkpoint, built
condition by condition: a row is written as soon as its condition is played (a Ctrl-C keeps
the finished rows), a condition the file already holds for the same measurement is not played
again (a rerun resumes the battery), and rows of another measurement are not replaced without
``--overwrite`` (``plan``; ``runs.refuse_replacing``, as eval.csv is kept), which also plays the
asked conditions again.

Each family's episodes (gusts, mean winds) are drawn from a generator of their own, seeded by
the seed and the family's name (``draws``); the turbulence from the env's, as the DR wind's.
"""

import os
import zlib

import numpy as np
from tqdm import tqdm

import runs
import sweep
from flags import fail, show_progress
from constants import SEA_STATE_SIGMA
from evaluation import counted_episodes, format_table, play_in_stage3
from heldout_winds import FAMILIES, StrongFamily, condition_label, conditions, wind_model

WINDS = tuple(FAMILIES)  # gusts, prevailing, slow, fast, strong: the battery's order
RATES = ("episodes", "success", "crash", "timeout", "capture_time_s")
HELDOUT_KEYS = ("wind", "sea_state", "sigma", "v_max", *RATES, "checkpoint_step", "seed")
TYPES = {"sea_state": int, "sigma": float, "v_max": float, "episodes": int, "success": float, "crash": float,
         "timeout": float, "capture_time_s": float, "seed": int}


def draws(seed, wind):
    """The generator of a family's episodes: seeded by (seed, crc32 of the family's name)."""
    return np.random.default_rng((seed, zlib.crc32(wind.encode())))


def play_condition(policy, wind, sea_state, v_max, episodes, num_envs=64, seed=0, on_step=None):
    """One row: ``policy``'s rates under ``wind`` at ``sea_state``'s sigma and ``v_max``."""
    sigma = SEA_STATE_SIGMA[sea_state]
    if isinstance(FAMILIES[wind], StrongFamily):
        r = sweep.play_capped(policy, sigma, v_max, episodes, num_envs, seed, on_step)
    else:
        r = play_in_stage3(policy, sigma, episodes, num_envs, seed, wind_model=wind_model(wind, draws(seed, wind)),
                           on_step=on_step)
    return {"wind": wind, "sea_state": sea_state, "sigma": sigma, "v_max": v_max, **{k: r[k] for k in RATES}}


def condition_key(row):
    """A row's condition: (wind, sea state, V_max)."""
    return row["wind"], int(row["sea_state"]), float(row["v_max"])


def measurement(row):
    """A row's measurement: (episodes counted, checkpoint, seed)."""
    return int(row["episodes"]), str(row["checkpoint_step"]), int(row["seed"])


def condition_text(row):
    """What a heldout.csv row measured, in words."""
    return (f"{row['wind']} at sea state {row['sea_state']}, V_max {float(row['v_max']):g}, {row['episodes']} "
            f"episodes, checkpoint {row['checkpoint_step']}, seed {row['seed']}")


def typed(row):
    """A heldout.csv row read back with numbers for numbers."""
    return {k: TYPES[k](v) if k in TYPES else v for k, v in row.items()}


def battery_order(row):
    w = row["wind"]
    return (WINDS.index(w) if w in WINDS else len(WINDS), w, int(row["sea_state"]), float(row["v_max"]))


def plan(path, conds, episodes, checkpoint_step, seed, overwrite=False):
    """(rows of ``path`` to keep, conditions to play) for ``conds`` measured with ``episodes``
    counted episodes of ``checkpoint_step`` at ``seed``. Rows of another measurement raise a
    one-line FileExistsError (``runs.refuse_replacing``) unless ``overwrite``, which drops them
    and plays every asked condition again; otherwise a condition the file holds is kept."""
    old = [typed(r) for r in runs.read_csv(path)] if os.path.exists(path) else []
    this = (episodes, str(checkpoint_step), seed)
    if not overwrite:
        runs.refuse_replacing(path, sorted({condition_text(r) for r in old if measurement(r) != this}))
    kept = [r for r in old if measurement(r) == this and not (overwrite and condition_key(r) in conds)]
    done = {condition_key(r) for r in kept}
    return kept, [c for c in conds if c not in done]


def run_battery(policy, out_csv, conds, episodes, num_envs=64, seed=0, progress=True, overwrite=False):
    """Play the conditions ``conds`` that ``out_csv`` lacks (``plan``), writing the file after
    each; returns (the asked conditions' rows, how many were already there)."""
    step = getattr(policy, "env_step", "scripted")
    counted = counted_episodes(episodes, num_envs)
    rows, todo = plan(out_csv, conds, counted, step, seed, overwrite)
    with tqdm(total=counted * len(todo), unit="episode", disable=not progress) as bar:
        for c in todo:
            bar.set_postfix_str(f"{c[0]}, sea state {c[1]}, V_max {c[2]:g}")
            row = play_condition(policy, *c, episodes, num_envs, seed, bar.update)
            rows = sorted([r for r in rows if condition_key(r) != c] + [{**row, "checkpoint_step": step, "seed": seed}],
                          key=battery_order)
            runs.write_csv(out_csv, HELDOUT_KEYS, rows)
    return [r for r in rows if condition_key(r) in set(conds)], len(conds) - len(todo)


def format_rows(rows):
    """Held-out rows as eval's table, a line per wind, sea state and V_max."""
    return format_table([{**r, "condition": condition_label(r["wind"], r["sea_state"], r["v_max"])} for r in rows],
                        "condition", "held-out wind")


def command(args, policy, out):
    """`python harlac.py eval --wind FAMILY...` (``all``: every family): the battery of ``policy``
    into OUT/heldout.csv, its rows printed; returns them."""
    winds = list(FAMILIES) if "all" in args.wind else list(dict.fromkeys(args.wind))
    path = os.path.join(out, "heldout.csv")
    os.makedirs(out, exist_ok=True)
    try:
        rows, kept = run_battery(policy, path, conditions(winds, args.sea_states), args.episodes, args.num_envs,
                                 args.seed, show_progress(args), args.overwrite)
    except FileExistsError as e:
        fail("eval", str(e))
    print(format_rows(rows))
    if kept == len(rows):
        print(f"{path} holds every asked condition already: nothing played")
    else:
        print(f"wrote {path}" + (f" ({kept} of the {len(rows)} conditions were there already)" if kept else ""))
    return rows
