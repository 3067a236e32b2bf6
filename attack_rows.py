"""attack.csv's bookkeeping: which rows a run's attacks hold and which they still lack.

Each row of attack.csv is one wind played against one checkpoint at one sigma
(``row_key``); a new attack replaces the rows it measures again and keeps the others
(``merge_rows``), and every (checkpoint, sigma) whose 8 corners were all played gets a
``worst-corner`` row (``with_worst_corner``). ``reproduce`` asks ``missing_winds`` and
``missing_snapshot_winds`` what is still to play; the summary and the claim read
``final_attack_rows``. Nothing here plays a wind (that is ``attack.py``), so it loads no torch.
"""

import os

import adversary
import runs
from adversary import ATTACK_EPISODES, FRESH_STEPS, SNAPSHOT_WINDS, WINDS, WORST_CORNER
from wind import WIND

KIT_MODEL = (WIND.tau_mean_s, WIND.a_max_mps2)  # the kit's adversarial wind model: 4 s, 4 m/s^2 (DESIGN 5)


def authority(row):
    """The adversarial wind model a row was played under: (tau_mean_s, a_max_mps2); a row written
    before attack.csv had the columns was played under the defaults (``wind.WIND``)."""
    return (float(row.get("tau_mean_s") or KIT_MODEL[0]), float(row.get("a_max_mps2") or KIT_MODEL[1]))


def run_authority(run_dir):
    """The authority run ``run_dir`` was trained with (its config.json; the defaults for dr,
    baseline-ss4, runs older than the keys and a folder of attack rows alone, without a
    config.json): what its attack plays by default."""
    if not os.path.exists(os.path.join(run_dir, "config.json")):
        return KIT_MODEL
    cfg = runs.read_config(run_dir)
    return float(cfg.wind_tau_mean_s), float(cfg.wind_a_max_mps2)


def row_key(row):
    """What an attack.csv row measured: (checkpoint step, sigma, authority, wind)."""
    return int(row["checkpoint_step"]), float(row["sigma"]), authority(row), row["wind"]


def with_worst_corner(rows):
    """``rows`` without their ``worst-corner`` rows, and with one for each (checkpoint, sigma,
    authority) where all 8 corners were played: a copy of the corner row that left Team A the
    least success."""
    played = [r for r in rows if r["wind"] != WORST_CORNER]
    out = list(played)
    for where in dict.fromkeys(row_key(r)[:3] for r in played):
        corners = [r for r in played if row_key(r)[:3] == where and r["wind"] in adversary.CORNERS]
        if {r["wind"] for r in corners} == set(adversary.CORNERS):  # the worst of all 8, or none
            worst = adversary.worst_corner(corners)
            out.append({**worst, "wind": WORST_CORNER, "corner": worst["wind"]})
    return out


def merge_rows(old, new):
    """attack.csv's rows after an attack: ``old`` (the file's) less those that ``new`` measures
    again (same checkpoint, sigma and wind), then ``new``, and the worst corners made anew."""
    again = {row_key(r) for r in new}
    return with_worst_corner([r for r in old if row_key(r) not in again] + list(new))


def expected_winds(method):
    """The winds ``attack`` plays against a run of ``method`` by default: all but ``learned``
    where the run has no wind agent."""
    return WINDS if method == "harl-ac" else tuple(w for w in WINDS if w != "learned")


def played_rows(run_dir, steps, sigma, episodes, fresh_steps, out=None, wind_model=None):
    """The rows of the run's attack.csv (in ``out``, default the run folder) for its checkpoint of
    ``steps`` env steps at ``sigma`` under ``wind_model`` ((tau_mean_s, a_max_mps2), default the
    run's own, ``run_authority``) that measured what is asked: at least ``episodes``, and for
    ``fresh`` a fresh agent trained at least ``fresh_steps`` (its attack_progress.csv). Rows of
    other checkpoints, sigmas or wind models, or of fewer episodes, are left out."""
    out = out or run_dir
    wind_model = run_authority(run_dir) if wind_model is None else tuple(map(float, wind_model))
    path, progress = os.path.join(out, "attack.csv"), os.path.join(out, "attack_progress.csv")
    curve = runs.read_csv(progress) if os.path.exists(progress) else []
    fresh_ok = bool(curve) and int(curve[-1]["env_step"]) >= fresh_steps
    rows = runs.read_csv(path) if os.path.exists(path) else []
    return [r for r in rows if r["checkpoint_step"] == str(steps) and float(r["sigma"]) == float(sigma)
            and authority(r) == wind_model and int(r["episodes"]) >= episodes and (fresh_ok or r["wind"] != "fresh")]


def missing_winds(run_dir, steps, sigma, episodes, fresh_steps, out=None, method=None, wind_model=None):
    """The default winds of a run of ``method`` (default: its config's; ``expected_winds``) that
    ``played_rows`` lacks, in ``WINDS``' order: what an attack of that checkpoint still has to play."""
    have = {r["wind"] for r in played_rows(run_dir, steps, sigma, episodes, fresh_steps, out, wind_model)}
    return [w for w in expected_winds(method or runs.read_config(run_dir).method) if w not in have]


def missing_snapshot_winds(run_dir, sigma, episodes, method=None, winds=None, out=None, wind_model=None):
    """{snapshot env step: the winds ``attack --snapshots`` still has to play against it} for each
    of the run's stage-3 snapshots that lacks some: of ``winds`` (default every wind but fresh; no
    ``learned`` where the run has no wind agent), at ``sigma`` (None: each snapshot's own)."""
    if winds is None:
        winds = [w for w in expected_winds(method or runs.read_config(run_dir).method) if w in SNAPSHOT_WINDS]
    missing = {}
    for path in runs.snapshots(run_dir):
        step = runs.snapshot_step(path)
        at = runs.load_checkpoint(path)["sigma"] if sigma is None else sigma
        have = {r["wind"] for r in played_rows(run_dir, step, at, episodes, 0, out, wind_model)}
        if [w for w in winds if w not in have]:
            missing[step] = [w for w in winds if w not in have]
    return missing


def attack_covers(run_dir, steps, sigma, episodes, fresh_steps, out=None, method=None):
    """Whether the run's attack.csv holds every default wind asked of that checkpoint."""
    return not missing_winds(run_dir, steps, sigma, episodes, fresh_steps, out, method)


def final_attack_rows(run_dir, sigma, episodes=ATTACK_EPISODES, fresh_steps=FRESH_STEPS, wind_model=None):
    """``played_rows`` of the run's final checkpoint (``runs.trained_steps``) under ``wind_model``
    (default the run's own): what the summary and the claim count, wind by wind (a run attacked,
    then trained further, keeps older rows; a run attacked before a wind existed counts for the
    winds it played)."""
    return played_rows(run_dir, runs.trained_steps(run_dir), sigma, episodes, fresh_steps, wind_model=wind_model)


def wind_models(run_dir):
    """The wind models (tau_mean_s, a_max_mps2) that the run's attack.csv holds rows of, in the
    order first played."""
    path = os.path.join(run_dir, "attack.csv")
    return list(dict.fromkeys(authority(r) for r in runs.read_csv(path))) if os.path.exists(path) else []


def own_wind(have, members):
    """(the hardest member's row or None, the run's own wind's row or None) of a snapshot's rows
    ``have`` (wind -> row): the hardest of ``members`` once all were played, and the harder of it
    and ``learned``."""
    played = [have[m] for m in members if m in have]
    hardest = min(played, key=lambda r: float(r["success"])) if members and len(played) == len(members) else None
    return hardest, min(filter(None, (have.get("learned"), hardest)), key=lambda r: float(r["success"]), default=None)
