"""Does a wind learner keep attacking over a whole run: not one constant, attacking, a less exploitable Team A?

Run from the repo root: ``python -m experiments.wind_candidates [FOLDER ...]``. A FOLDER holds
the run folders of one wind learner (default: ``results/``, the kit's HARL-AC, whose wind
learner is ``crowding``, and every ``results/experiments/wind-<learner>/``), each ``harlac.py
train --wind-happo ...`` to the end, then

    python harlac.py attack RUN --snapshots --sigma 7    # every stage-3 snapshot, all winds but fresh
    python harlac.py attack RUN --sigma 7                # the final checkpoint, with a fresh wind
    python harlac.py eval RUN

Each run is held against the targets below; the reference of the last two is the median over
the paper's single wind agent's runs, ``results/experiments/single-wind/harl-ac-seed*``, of the same measurement (final checkpoint,
sigma 7, 512 episodes a wind), read from their attack.csv, not typed in:

| target          | measured as                                                                      |
|-----------------|----------------------------------------------------------------------------------|
| ``stage3``      | the first entry to stage 3 (transitions.csv) within 11 M env steps                |
| ``success``     | training success of the last iteration's 512 episodes >= 70% (1 - T_adv)          |
| ``eval``        | eval success at sea states 0 and 4 >= 95%                                         |
| ``varying``     | at every snapshot its own wind's mean spreads >= 0.2 (std over states) on >= 2 axes, or, for a population, its members' average means differ pairwise by >= 0.5 on some axis (``how`` says which) |
| ``attacking``   | its own wind at its mean leaves less success than the zero action, averaged over the snapshots |
| ``worst_corner``, ``fresh`` | at the final checkpoint at least the reference median             |
| ``fresh_agents`` | the mean over 3 fresh agents (seeds 0-2, ``experiments.fresh_seeds``) at least the reference median of the same |

It writes ``summary.csv`` (a row per run) and ``snapshots.csv`` (a row per run x snapshot) to
``results/experiments/wind-candidates/`` and draws ``figures/wind_candidates_stage3.png`` (the
attacks along stage 3) and ``figures/wind_candidates_training.png`` (the diagnostics).
"""

import glob
import os
import statistics

from experiments import data_dir, parser  # first: it sets OpenMP's wait policy before torch loads
from attack_rows import final_attack_rows  # noqa: I001
from experiments.fresh_seeds.__main__ import AGENTS as FRESH_AGENTS, REFERENCE, fresh_rates
from experiments.per_run_table.__main__ import wall_minutes
from figures.adversary import adversary_stage3, adversary_training
import runs

SIGMA, STAGE3_BY, SUCCESS_AT_LEAST, EVAL_AT_LEAST = 7.0, 11_000_000, 0.70, 0.95
SPREAD, AXES, MEMBERS_APART = 0.2, 2, 0.5
KIT = "results"  # the kit's HARL-AC runs: its wind learner, config.WIND_HAPPO, is the crowding one
SUMMARY_KEYS = ("learner", "run", "wind_happo", "env_step", "stage3_step", "success", "eval_ss0", "eval_ss4", "wall_min",
                "snapshots", "varying_snapshots", "how", "saturated", "own", "zero", "final_own", "final_zero",
                "worst_corner", "worst_corner_name", "fresh", "fresh_agents", "reference_worst_corner", "reference_fresh",
                "reference_fresh_agents", "stage3_ok", "success_ok", "eval_ok", "varying_ok", "attacking_ok",
                "worst_corner_ok", "fresh_ok", "fresh_agents_ok")
SNAPSHOT_KEYS = ("learner", "run", "step", "own", "zero", "worst_corner", "worst_corner_name", "best_scripted",
                 "saturated", "spread_x", "spread_y", "spread_z", "member_means", "member_spread", "varying", "how")
SCRIPTED = ("dr", "push-away", "push-along-velocity")


def varying(row):
    """(whether, how) the own wind of one attack row is not one constant: 'states' if its mean
    spreads >= SPREAD on >= AXES axes (for a population, within a member, averaged over the
    members), else 'members' if a population's members' average means differ pairwise by >=
    MEMBERS_APART on some axis, else ''."""
    means = [[float(v) for v in m.split()] for m in row.get("wind_member_means", "").split(" | ") if m.strip()]
    spread = ([float(v) for v in row["wind_member_spread"].split()] if means
              else [float(row[f"wind_spread_{a}"]) for a in "xyz"])
    if sum(s >= SPREAD for s in spread) >= AXES:
        return True, "states"
    apart = len(means) > 1 and all(max(abs(a - b) for a, b in zip(means[i], means[j])) >= MEMBERS_APART
                                   for i in range(len(means)) for j in range(i + 1, len(means)))
    return (True, "members") if apart else (False, "")


def by_checkpoint(run):
    """{checkpoint env step: {wind: attack.csv row}} of a run's rows at SIGMA."""
    out = {}
    for r in runs.read_csv(os.path.join(run, "attack.csv")):
        if float(r["sigma"]) == SIGMA:
            out.setdefault(int(r["checkpoint_step"]), {})[r["wind"]] = r
    return out


def pct(row):
    return 100 * float(row["success"]) if row else float("nan")


def snapshot_rows(learner, run):
    final = runs.trained_steps(run)
    rows = []
    for step, winds in sorted(by_checkpoint(run).items()):
        if step == final or "learned" not in winds or "worst-corner" not in winds:
            continue  # the final checkpoint is the summary's; a snapshot row needs its own wind and corners
        own = winds["learned"]
        ok, how = varying(own)
        rows.append({"learner": learner, "run": os.path.basename(run), "step": step, "own": pct(own),
                     "zero": pct(winds.get("zero")), "worst_corner": pct(winds["worst-corner"]),
                     "worst_corner_name": winds["worst-corner"]["corner"],
                     "best_scripted": min(pct(winds[w]) for w in SCRIPTED if w in winds),
                     "saturated": float(own["wind_saturated"]),
                     **{f"spread_{a}": float(own[f"wind_spread_{a}"]) for a in "xyz"},
                     "member_means": own.get("wind_member_means", ""), "member_spread": own.get("wind_member_spread", ""),
                     "varying": ok, "how": how})
    return rows


def fresh_agents(run):
    """Mean success (%) over the run's FRESH_AGENTS fresh agents (``experiments.fresh_seeds``),
    nan unless all were played."""
    rates = fresh_rates(run, FRESH_AGENTS)
    return float("nan") if None in rates else statistics.fmean(rates)


def reference():
    """Median over the single wind agent's runs (REFERENCE) of the final checkpoint's worst
    corner, fresh wind and mean over fresh agents (%)."""
    found = sorted(glob.glob(REFERENCE))
    got = [{r["wind"]: pct(r) for r in final_attack_rows(run, SIGMA)} for run in found]
    agents = [fresh_agents(run) for run in found]
    return (statistics.median(g["worst-corner"] for g in got if "worst-corner" in g),
            statistics.median(g["fresh"] for g in got if "fresh" in g),
            statistics.median(agents) if agents and all(a == a for a in agents) else float("nan"))


def summary_row(learner, run, snaps, ref_corner, ref_fresh, ref_agents):
    cfg = runs.read_config(run)
    progress = runs.read_csv(os.path.join(run, "progress.csv"))
    entries = [int(t["env_step"]) for t in runs.read_csv(os.path.join(run, "transitions.csv")) if t["to_stage"] == "3"]
    ev = {e["sea_state"]: float(e["success"]) for e in runs.read_csv(os.path.join(run, "eval.csv"))} \
        if os.path.exists(os.path.join(run, "eval.csv")) else {}
    final = {r["wind"]: r for r in final_attack_rows(run, SIGMA)}
    hows = {s["how"] for s in snaps}
    row = {"learner": learner, "run": os.path.basename(run), "wind_happo": " ".join(f"{k}={v}" for k, v in cfg.wind_happo.items()),
           "env_step": int(progress[-1]["env_step"]), "stage3_step": entries[0] if entries else "",
           "success": float(progress[-1]["success"]), "eval_ss0": ev.get("0", float("nan")),
           "eval_ss4": ev.get("4", float("nan")), "wall_min": wall_minutes(progress), "snapshots": len(snaps),
           "varying_snapshots": sum(s["varying"] for s in snaps), "how": "+".join(sorted(hows - {""})),
           "saturated": statistics.fmean(s["saturated"] for s in snaps) if snaps else float("nan"),
           "own": statistics.fmean(s["own"] for s in snaps) if snaps else float("nan"),
           "zero": statistics.fmean(s["zero"] for s in snaps) if snaps else float("nan"),
           "final_own": pct(final.get("learned")), "final_zero": pct(final.get("zero")),
           "worst_corner": pct(final.get("worst-corner")),
           "worst_corner_name": final["worst-corner"]["corner"] if "worst-corner" in final else "",
           "fresh": pct(final.get("fresh")), "fresh_agents": fresh_agents(run),
           "reference_worst_corner": ref_corner, "reference_fresh": ref_fresh, "reference_fresh_agents": ref_agents}
    row.update(stage3_ok=bool(entries) and entries[0] <= STAGE3_BY, success_ok=row["success"] >= SUCCESS_AT_LEAST,
               eval_ok=min(row["eval_ss0"], row["eval_ss4"]) >= EVAL_AT_LEAST,
               varying_ok=bool(snaps) and all(s["varying"] for s in snaps), attacking_ok=row["own"] < row["zero"],
               worst_corner_ok=row["worst_corner"] >= ref_corner, fresh_ok=row["fresh"] >= ref_fresh,
               fresh_agents_ok=row["fresh_agents"] >= ref_agents)
    return row


def main():
    cli = parser(__spec__.name, __doc__)
    cli.add_argument("folders", nargs="*", help="folders of a learner's run folders (default results/ and results/experiments/wind-*)")
    args = cli.parse_args()
    folders = args.folders or [KIT] + sorted(glob.glob(os.path.join("results", "experiments", "wind-*")))
    folders = [f for f in folders if os.path.basename(f) != "wind-candidates"]
    ref_corner, ref_fresh, ref_agents = reference()
    summary, snapshots, drawn = [], [], {}
    for folder in folders:
        learner = "crowding" if folder.rstrip("/") == KIT else os.path.basename(folder.rstrip("/")).removeprefix("wind-")
        for run in sorted(glob.glob(os.path.join(folder, "harl-ac-seed*"))):
            if not os.path.exists(os.path.join(run, "attack.csv")):
                print(f"{run}: no attack.csv yet, left out")
                continue
            snaps = snapshot_rows(learner, run)
            snapshots += snaps
            summary.append(summary_row(learner, run, snaps, ref_corner, ref_fresh, ref_agents))
            drawn.setdefault(learner, []).append(run)
    out = data_dir("wind-candidates")
    runs.write_csv(os.path.join(out, "summary.csv"), SUMMARY_KEYS, summary)
    runs.write_csv(os.path.join(out, "snapshots.csv"), SNAPSHOT_KEYS, snapshots)
    print(f"reference (median of {REFERENCE}): worst corner {ref_corner:.1f}%, fresh {ref_fresh:.1f}%, "
          f"mean of {FRESH_AGENTS} fresh agents {ref_agents:.1f}%")
    print("| learner | run | stage 3 at (M) | success | eval SS0 / SS4 | varying snapshots | saturated | own / zero "
          "over snapshots | final worst corner | final fresh | fresh agents' mean | wall (min) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in summary:
        stage3 = f"{r['stage3_step'] / 1e6:.2f}" if r["stage3_step"] != "" else "-"
        print(f"| {r['learner']} | {r['run']} | {stage3} | {100 * r['success']:.1f} | {100 * r['eval_ss0']:.1f} / "
              f"{100 * r['eval_ss4']:.1f} | {r['varying_snapshots']}/{r['snapshots']} {r['how']} | {r['saturated']:.2f} | "
              f"{r['own']:.1f} / {r['zero']:.1f} | {r['worst_corner']:.1f} ({r['worst_corner_name']}) | {r['fresh']:.1f} | "
              f"{r['fresh_agents']:.1f} | {r['wall_min']:.0f} |")
    colors = dict(zip(drawn, ("tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown", "tab:cyan")))
    labels = {k: k for k in drawn}
    with_snapshots = {k: v for k, v in drawn.items() if any(s["learner"] == k for s in snapshots)}
    if with_snapshots:
        print(adversary_stage3(with_snapshots, "figures", SIGMA, "wind_candidates_stage3.png", labels, colors))
    print(adversary_training(drawn, "figures", "wind_candidates_training.png", labels, colors))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
