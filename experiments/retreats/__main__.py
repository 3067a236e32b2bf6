"""How long does a stage retreat keep a run below the stage it left, and would the falling or restart rule shorten it?

Run from the repo root: ``python -m experiments.retreats [RESULTS]``. Sec. 3.4 retreats when
the EMA r_bar of the batch success rate falls under 0.3, and r_bar is not reset at a
transition, so a retreat leaves it just under 0.3: from there, with beta = 0.02 on a rising
batch, r_bar needs 28-29 batches of 512 episodes at 100 % to pass 0.6 again. For each
``<method>-seed<k>`` run folder of RESULTS (default ``results``) it reads transitions.csv and
progress.csv and writes ``RESULTS/experiments/retreats/retreats.csv``, a row per retreat: the
batch, env step and r_bar of the retreat, the stage left and entered, the steps until the run
was above the lower stage again (the stint) and their share of the run's steps, the stint's
EMA updates against the fewest a team at 100 % would need from that r_bar, and the success
rate over the stint: the median and min of progress.csv's ``success`` (the last 512 finished
episodes, on the stint's rows whose 512 episodes were all played in it) and the lowest batch rate.

Then ``replay.csv``: the stints replayed under ``retreat_rule="falling"`` (``curriculum.may_retreat``:
a retreat only on a batch whose rate is below the r_bar it meets). The curriculum reads nothing
but the batch rates, and progress.csv has no column of them: its ``success`` is a window
of the last 512 episodes at each iteration's end, not the curriculum's batches (which start
afresh at a transition and end mid-iteration). They are recovered from the logged r_bar:
``episodes`` gives where each batch ends, and of the 513 rates k / 512 exactly one makes
``curriculum.ema_update`` land on the r_bar progress.csv wrote (6 significant digits); the
rates of warm-up batches, which leave r_bar as it was, are not in the CSVs. Each run's
checkpoint.pt keeps ``StageCurriculum.history`` with every batch's rate: the recovered rates are
checked against it, and the warm-up rates taken from it. The literal rule replayed on them must
give transitions.csv and every logged r_bar to the digit before the option is replayed. A replay
holds each batch as it was played: past the first batch where the option's stage differs from
the logged one, it is the same rates under another stage, a what-if. Prints the tables as
Markdown.

Last ``restart.csv``: each retreat replayed under ``retreat_rule="restart"`` (the falling rule's
guard, and r_bar := r on the first batch after the retreat's warm-up) up to the batch where it
advances back, a row per retreat: that batch and env step against the logged (literal) ones,
and the env steps saved and their share of the run. Up to there the replay is exact, as long as
it retreats at the logged batch and the logged run stayed in the lower stage until then
(``exact``): the team plays the same lower stage under both rules and the curriculum reads the
same rates. Past it the team would be in the higher stage, on other data, so the steps saved are
steps of the lower stage that the run would have spent in the higher one instead.
"""

import math
import os
import statistics

import numpy as np

from experiments import data_dir, parser  # first: it sets OpenMP's wait policy before torch loads
from curriculum import (ADVANCE_THRESHOLD, BATCH_EPISODES, BETA_UP, RETREAT_THRESHOLD, WARMUP_BATCHES,  # noqa: I001
                        StageCurriculum, ema_update)
from runs import format_value, load_checkpoint, read_csv, run_dir, write_csv
from task import VARIANTS

SEEDS = 5
WINDOW_EPISODES = 512  # progress.WINDOW_EPISODES, the episodes behind ``success`` (not imported: it loads PyBullet)
RETREAT_KEYS = ("run", "batch", "env_step", "r_bar", "from_stage", "to_stage", "back_batch", "back_step",
                "stint_steps", "stint_share", "ema_updates", "fewest_updates", "success_median", "success_min",
                "batch_min")
REPLAY_KEYS = ("run", "batch", "env_step", "r_bar", "cascade_below", "first_rate", "r_bar_after_first", "back_step",
               "option_retreats", "option_back_step", "steps_saved", "option_same_run")
RESTART_KEYS = ("run", "batch", "env_step", "r_bar", "back_batch", "back_step", "restart_rate", "restart_back_batch",
                "restart_back_step", "batches_saved", "steps_saved", "saved_share", "exact")


# ----------------------------------------------------------------- the batch rates from the CSVs
def invert_ema(r_bar, logged, n=BATCH_EPISODES):
    """Sec. 3.4's EMA update inverted: the rate k / n of the one batch of n episodes whose update of
    ``r_bar`` (``curriculum.ema_update``, beta as the rate decides) progress.csv writes as ``logged``
    (``runs.format_value``); a ValueError unless exactly one k does."""
    found = [k for k in range(n + 1) if format_value(ema_update(r_bar, k / n)) == logged]
    if len(found) != 1:
        raise ValueError(f"{len(found)} batch rates k / {n} update r_bar {r_bar!r} to the logged {logged}.")
    return found[0] / n


def batch_rates(rows, transitions):
    """The curriculum's batches of a run from its progress.csv ``rows`` and transitions.csv
    ``transitions``: dicts of batch (from 1), env_step, success_rate (None in a warm-up: the
    CSVs do not hold it), r_bar after it and warmup. Batches fill with each iteration's
    ``episodes`` and start empty after a transition (``StageCurriculum.record``); a ValueError
    where one iteration updated the EMA twice, as its rates could not be told apart."""
    moved = {int(t["batch"]) for t in transitions}
    batches, r_bar, pending, warmup = [], 0.0, 0, 0
    for row in rows:
        pending += int(row["episodes"])
        updates = 0
        while pending >= BATCH_EPISODES:
            pending -= BATCH_EPISODES
            rate = None
            if warmup:
                warmup -= 1
            else:
                rate, updates = invert_ema(r_bar, row["r_bar"]), updates + 1
                r_bar = ema_update(r_bar, rate)
            batches.append(dict(batch=len(batches) + 1, env_step=int(row["env_step"]), success_rate=rate,
                                r_bar=r_bar, warmup=rate is None))
            if len(batches) in moved:
                pending, warmup = 0, WARMUP_BATCHES
        if updates > 1:
            raise ValueError(f"iteration {row['iteration']} updated the EMA {updates} times: their rates cannot be "
                             "told apart from one logged r_bar.")
    return batches


def replay(batches, rule):
    """A StageCurriculum under ``rule`` fed the ``batches`` (one record call of 512 episodes each). A
    batch without a rate may only be one the replay spends in its warm-up."""
    c = StageCurriculum(retreat_rule=rule)
    for b in batches:
        if b["success_rate"] is None and c.warmup_left == 0:
            raise ValueError(f"batch {b['batch']}: the replay updates the EMA on a batch whose rate is unknown.")
        k = round((b["success_rate"] or 0.0) * BATCH_EPISODES)
        c.record(np.arange(BATCH_EPISODES) < k, b["env_step"])
    return c


def logged_r_bar_kept(rows, history):
    """Whether every progress.csv row's r_bar is, to the digit, the r_bar after that iteration's batches in
    ``history`` (``StageCurriculum.history``)."""
    r_bar, i = 0.0, 0
    for row in rows:
        while i < len(history) and history[i]["env_step"] <= int(row["env_step"]):
            r_bar, i = history[i]["r_bar"], i + 1
        if format_value(r_bar) != row["r_bar"]:
            return False
    return True


def checked_batches(run, rows, transitions):
    """The run's batches (``batch_rates``), each recovered rate equal to checkpoint.pt's history and its
    warm-up rates filled from there; the literal replay checked against transitions.csv and every logged
    r_bar. Returns (batches, the count of rates recovered from the CSVs, the count of them checked)."""
    batches = batch_rates(rows, transitions)
    recovered = sum(not b["warmup"] for b in batches)
    path = os.path.join(run, "checkpoint.pt")
    history = load_checkpoint(path)["curriculum"]["history"] if os.path.exists(path) else []
    for b, h in zip(batches, history):
        if not b["warmup"] and (b["success_rate"], b["env_step"]) != (h["success_rate"], h["env_step"]):
            raise ValueError(f"{run}: batch {b['batch']}'s rate from progress.csv differs from checkpoint.pt's.")
        b["success_rate"] = h["success_rate"]
    literal = replay(batches, "literal")
    as_logged = [{k: str(format_value(v)) for k, v in t.items()} for t in literal.transitions]
    if as_logged != transitions or not logged_r_bar_kept(rows, literal.history):
        raise ValueError(f"{run}: the literal rule replayed on the recovered rates is not the logged run.")
    return batches, recovered, sum(not b["warmup"] for b in batches[:len(history)])


# ----------------------------------------------------------------- the stints
def cascade_below(r_bar, retreat=RETREAT_THRESHOLD):
    """Sec. 3.4 after a retreat that left ``r_bar`` < 0.3: the batch rate under which the first batch after
    the warm-up retreats again under the literal rule, (0.3 - 0.98 r_bar) / 0.02 (above 1 for r_bar <
    0.2857: every batch). A rate in [r_bar, it) rises or holds and retreats only under the literal rule."""
    return (retreat - (1.0 - BETA_UP) * r_bar) / BETA_UP


def fewest_updates(r_bar, advance=ADVANCE_THRESHOLD):
    """EMA updates a team winning every episode needs from ``r_bar`` to pass ``advance`` (Sec. 3.4)."""
    n = 0
    while r_bar <= advance:
        r_bar, n = ema_update(r_bar, 1.0), n + 1
    return n


def stints(transitions):
    """Each retreat among transitions.csv's rows with the first later transition into a stage above the
    one it entered (None if the run ended below): [(retreat, back)]."""
    out = []
    for i, t in enumerate(transitions):
        lower = int(t["to_stage"])
        if lower < int(t["from_stage"]):
            out.append((t, next((u for u in transitions[i + 1:] if int(u["to_stage"]) > lower), None)))
    return out


def stint_rows(rows, start, end):
    """The progress.csv rows of the iterations after the one at env step ``start`` up to the one at
    ``end`` whose last WINDOW_EPISODES episodes were all played after ``start``."""
    out, played = [], 0
    for r in rows:
        if start < int(r["env_step"]) <= end:
            played += int(r["episodes"])
            if played >= WINDOW_EPISODES:
                out.append(r)
    return out


def retreat_rows(name, rows, transitions, batches):
    """retreats.csv's rows of one run (RETREAT_KEYS)."""
    out, total = [], int(rows[-1]["env_step"])
    for t, back in stints(transitions):
        start, batch = int(t["env_step"]), int(t["batch"])
        end = int(back["env_step"]) if back else total
        success = [float(r["success"]) for r in stint_rows(rows, start, end)] or [math.nan]
        played = batches[batch:int(back["batch"]) if back else None]
        out.append(dict(run=name, batch=batch, env_step=start, r_bar=float(t["r_bar"]),
                        from_stage=int(t["from_stage"]), to_stage=int(t["to_stage"]),
                        back_batch=int(back["batch"]) if back else "", back_step=end if back else "",
                        stint_steps=end - start, stint_share=(end - start) / total,
                        ema_updates=sum(not b["warmup"] for b in played),
                        fewest_updates=fewest_updates(float(t["r_bar"])),
                        success_median=statistics.median(success), success_min=min(success),
                        batch_min=min((b["success_rate"] for b in played if b["success_rate"] is not None),
                                      default=math.nan)))
    return out


def replay_rows(name, transitions, batches, option):
    """replay.csv's rows of one run (REPLAY_KEYS): each logged retreat against ``option``, the
    StageCurriculum of the falling rule replayed on the run's ``batches``."""
    out = []
    for t, back in stints(transitions):
        batch, lower = int(t["batch"]), int(t["to_stage"])
        # the first batch after the warm-up, in the lower stage (none where the run ended before it)
        first = batches[batch + WARMUP_BATCHES] if batch + WARMUP_BATCHES < len(batches) else {}
        retreats = any(u["batch"] == batch and u["to_stage"] == lower for u in option.transitions)
        again = next((u for u in option.transitions if u["batch"] > batch and u["to_stage"] > lower), None)
        back_step = int(back["env_step"]) if back else None
        option_back = (again["env_step"] if again else None) if retreats else int(t["env_step"])
        out.append(dict(run=name, batch=batch, env_step=int(t["env_step"]), r_bar=float(t["r_bar"]),
                        cascade_below=cascade_below(float(t["r_bar"])), first_rate=first.get("success_rate", ""),
                        r_bar_after_first=first.get("r_bar", ""),
                        back_step="" if back_step is None else back_step, option_retreats=retreats,
                        option_back_step="" if option_back is None else option_back,
                        steps_saved="" if None in (back_step, option_back) else back_step - option_back,
                        option_same_run=same_moves(option, transitions)))
    return out


def restart_rows(name, total, transitions, batches):
    """restart.csv's rows of one run (RESTART_KEYS): each logged retreat against the restart rule replayed on
    the run's ``batches`` up to the batch where the logged run went above the lower stage again (all of them
    where it never did), ``total`` the run's env steps. The replay goes on to the restart's first transition
    after the retreat; ``exact`` where it retreated at the logged batch with the logged history, that
    transition is an advance, and the logged run made none in between."""
    out = []
    for t, back in stints(transitions):
        batch, lower = int(t["batch"]), int(t["to_stage"])
        restart = replay(batches[:int(back["batch"]) if back else None], "restart")
        literal = replay(batches[:batch], "literal")
        again = next((u for u in restart.transitions if u["batch"] > batch), None)
        logged_between = [u for u in transitions if batch < int(u["batch"]) < (again["batch"] if again else math.inf)]
        exact = (restart.history[:batch] == literal.history and again is not None and again["to_stage"] > lower
                 and not logged_between and any(u["batch"] == batch and u["to_stage"] == lower
                                                for u in restart.transitions))
        first = restart.history[batch + WARMUP_BATCHES] if batch + WARMUP_BATCHES < len(restart.history) else {}
        saved = int(back["env_step"]) - again["env_step"] if exact and back else None
        out.append(dict(run=name, batch=batch, env_step=int(t["env_step"]), r_bar=float(t["r_bar"]),
                        back_batch=int(back["batch"]) if back else "", back_step=int(back["env_step"]) if back else "",
                        restart_rate=first.get("success_rate", ""),
                        restart_back_batch=again["batch"] if exact else "",
                        restart_back_step=again["env_step"] if exact else "",
                        batches_saved=int(back["batch"]) - again["batch"] if saved is not None else "",
                        steps_saved="" if saved is None else saved,
                        saved_share="" if saved is None else saved / total, exact=exact))
    return out


def same_moves(curriculum, transitions):
    """Whether ``curriculum`` made the stage changes of transitions.csv's rows, at the same batches."""
    return [(t["batch"], t["to_stage"]) for t in curriculum.transitions] == [
        (int(t["batch"]), int(t["to_stage"])) for t in transitions]


# ----------------------------------------------------------------- the tables
def markdown(keys, rows):
    """A Markdown table of ``rows`` with the columns ``keys``, floats to 4 significant digits."""
    cell = lambda v: f"{v:.4g}" if isinstance(v, float) else str(v)  # noqa: E731
    return "\n".join([f"| {' | '.join(keys)} |", "|" + "---|" * len(keys)]
                     + [f"| {' | '.join(cell(r[k]) for k in keys)} |" for r in rows])


def main(results="results"):
    retreats, replays, restarts, recovered, checked, runs_read, curricula, same = [], [], [], 0, 0, 0, 0, 0
    calm, calm_same = 0, 0  # the curriculum runs without a retreat, and those the restart replays as logged
    for variant in VARIANTS:
        for seed in range(SEEDS):
            run = run_dir(results, variant, seed)
            if not os.path.exists(os.path.join(run, "progress.csv")):
                continue
            rows = read_csv(os.path.join(run, "progress.csv"))
            transitions = read_csv(os.path.join(run, "transitions.csv"))
            runs_read += 1
            if rows[0]["r_bar"] == "nan":  # no stage curriculum: baseline-ss4
                continue
            batches, n, n_checked = checked_batches(run, rows, transitions)
            recovered, checked = recovered + n, checked + n_checked
            option = replay(batches, "falling")
            curricula, same = curricula + 1, same + same_moves(option, transitions)
            retreats += retreat_rows(os.path.basename(run), rows, transitions, batches)
            replays += replay_rows(os.path.basename(run), transitions, batches, option)
            restarts += restart_rows(os.path.basename(run), int(rows[-1]["env_step"]), transitions, batches)
            if not stints(transitions):
                calm, calm_same = calm + 1, calm_same + same_moves(replay(batches, "restart"), transitions)
    out = data_dir("retreats", results)
    write_csv(os.path.join(out, "retreats.csv"), RETREAT_KEYS, retreats)
    write_csv(os.path.join(out, "replay.csv"), REPLAY_KEYS, replays)
    write_csv(os.path.join(out, "restart.csv"), RESTART_KEYS, restarts)
    saved = [r["steps_saved"] for r in restarts if r["steps_saved"] != ""]
    print(f"{runs_read} runs read; {recovered} batch rates recovered from progress.csv ({checked} checked against "
          "checkpoint.pt's history: all equal); the literal rule replayed on them gives every run's transitions.csv "
          f"and logged r_bar; the falling rule replayed on them makes the same stage changes in {same} of the "
          f"{curricula} runs with a stage curriculum")
    print(f"the restart rule replayed on them makes the same stage changes in {calm_same} of the {calm} curriculum "
          f"runs without a retreat; up to its advance back, exact in {sum(r['exact'] for r in restarts)} of the "
          f"{len(restarts)} retreats, it saves {sum(saved)} env steps of the lower stage ({len(saved)} retreats)")
    tables = (markdown(RETREAT_KEYS, retreats), markdown(REPLAY_KEYS, replays), markdown(RESTART_KEYS, restarts))
    print("\n" + "\n\n".join(tables))
    print(f"\nwrote {', '.join(os.path.join(out, f) for f in ('retreats.csv', 'replay.csv', 'restart.csv'))}")


if __name__ == "__main__":
    cli = parser(__spec__.name, __doc__)
    cli.add_argument("results", nargs="?", default="results", help="folder of the run folders (default results)")
    main(cli.parse_args().results)
