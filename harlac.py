"""HARL-AC teaching kit: the command line.

``python harlac.py train`` trains a run (``train.py``), ``eval`` evaluates it across sea
states (``evaluation.py``), ``reproduce`` trains and evaluates every method x seed
(``reproduce.py``), ``attack`` measures how far each wind lowers a frozen Team A
(``attack.py``), ``sweep`` evaluates over a grid of sigma x V_max (``sweep.py``), ``figures``
rebuilds every figure (``figures/make_figures.py``) and ``play`` renders a trained policy
(``replay.py``). Every command has ``--help``.

Results are never silently replaced: ``eval``, ``sweep`` and ``play`` refuse to write over a
file of other conditions (other sea states, episodes, grid points, runs, checkpoint; a GIF of
other flags) without ``--overwrite``, in one line naming ``--out`` (``--gif``) and
``--overwrite`` (for committed results, which git tracks, another ``--out`` or a copy of the
run instead: ``runs.replacing_advice``): each of their files is one measurement of one
checkpoint, read whole (``runs.py`` says why they do not merge). ``attack`` keeps the rows of
other winds and checkpoints (``attack.py``).
"""

import argparse
import dataclasses
import os
import sys

import openmp  # noqa: F401  (first of the kit's modules: it must precede torch's import)
import heldout_winds
import sweep
from flags import (ROUND_UP, Parser, add_eval_flags, check_run_folder, count, fail, key_value, nearest, non_negative,
                   show_progress, speed)
from config import AUTHORITY_RULES, COUNT_FIELDS, HELP, WIND_HAPPO, WIND_SEARCHES, TrainConfig, default_update_threads
from constants import CONTROL_DT_S, SEA_STATE_SIGMA
from hyperparameters import MEMBER_INITS
from curriculum import RETREAT_RULES
from task import METHODS, SIGMA_RULES

# Only light modules above (NumPy at most): the heavy ones (torch through runs, happo and
# attack; PyBullet through catch_env; matplotlib through the figures) are imported inside the
# command that needs them, so that --help and a misused flag answer at once.

CHOICES = {"method": METHODS, "sigma_rule": SIGMA_RULES, "retreat_rule": RETREAT_RULES,
           "authority_rule": AUTHORITY_RULES, "wind_search": WIND_SEARCHES}  # flags that take one of these


def parse_train_args(argv):
    parser = Parser(prog="harlac.py train", description="Train HARL-AC, DR or Baseline SS4 "
                    "(Sec. 3.4-4.2). Every flag defaults to the paper's / the kit's run. Team A learns "
                    "with Appendix B's HAPPO settings (config.json: team_a_happo), Team B with them "
                    "changed where --wind-happo says (config.json: wind_happo).")
    for f in dataclasses.fields(TrainConfig):
        if f.name == "team_a_happo":  # no flag: Appendix B's settings
            continue
        flag = "--" + f.name.replace("_", "-")
        if f.name == "wind_happo":  # a dict of HAPPOConfig fields, given as KEY=VALUE pairs
            parser.add_argument(flag, nargs="+", type=key_value, default=None, metavar="KEY=VALUE",
                                help=HELP[f.name] + f" (default: {' '.join(f'{k}={v}' for k, v in WIND_HAPPO.items())})")
            continue
        kind = type(f.default)  # every other field but team_a_happo has a plain default
        kind = count if f.name in COUNT_FIELDS else non_negative if f.name == "seed" else kind
        extra = {"choices": CHOICES[f.name]} if f.name in CHOICES else {}
        shown = "" if f.name in ("out", "update_threads", "sigma_rule") else f" (default: {f.default})"
        if kind is bool:  # --x / --no-x; not given leaves the default (or the run's)
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=None,
                                help=HELP[f.name] + shown)
            continue
        parser.add_argument(flag, type=kind, default=None, help=HELP[f.name] + shown, **extra)
    parser.add_argument("--resume", metavar="DIR", default=None,
                        help="continue the run in DIR from its last checkpoint; other flags must match "
                             "its config.json (only --total-steps may change)")
    parser.add_argument("--overwrite", action="store_true",
                        help="start a fresh run in --out even if it holds one (its files are deleted first)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar (the per-iteration lines stay); "
                        "it is drawn only where stderr is a terminal, so a log written to a file has none")
    args = parser.parse_args(argv)
    if args.resume and args.overwrite:
        parser.error("--resume continues a run and --overwrite deletes it: give one of them.")
    given = {k: v for k, v in vars(args).items() if v is not None and k not in ("resume", "no_progress", "overwrite")}
    if "wind_happo" in given:
        given["wind_happo"] = dict(given["wind_happo"])
    if args.resume:
        import runs
        from config import train_config_from_json

        check_run_folder("train", args.resume, "--resume")
        path = os.path.join(args.resume, "config.json")
        if not os.path.exists(os.path.join(args.resume, "checkpoint.pt")) or not os.path.exists(path):
            parser.error(f"--resume {args.resume}: no config.json and checkpoint.pt there to resume from.")
        try:
            saved = runs.read_config_dict(args.resume)
            resolved = dataclasses.asdict(train_config_from_json(saved, path))  # old keys as they were meant
        except ValueError as e:
            fail("train", f"--resume: {e}")
        clash = {k: (resolved[k], v) for k, v in given.items()
                 if k not in ("total_steps", "out") and resolved.get(k) != v}
        if clash:
            parser.error("--resume: these flags differ from the run's config.json: " + ", ".join(
                f"{k} (run: {a!r}, given: {b!r})" for k, (a, b) in clash.items()))
        saved.update(given)
        saved["out"] = args.resume  # the folder given, wherever the run was started from
        try:
            return train_config_from_json(saved, path), True, show_progress(args), False
        except ValueError as e:
            fail("train", f"--resume: {e}")
    if "update_threads" not in given:
        given["update_threads"] = default_update_threads()
    try:
        return TrainConfig(**given), False, show_progress(args), args.overwrite
    except ValueError as e:
        parser.error(str(e))


def train_command(argv):
    """`python harlac.py train`: exit status 0 when the budget is reached, 130 when stopped."""
    cfg, resume, progress, overwrite = parse_train_args(argv)
    from train import train

    print(f"torch threads: the rollout {cfg.torch_threads}, the update {cfg.update_threads} "
          "(--torch-threads, --update-threads)")
    try:
        trainer = train(cfg, resume, progress, overwrite)
    except ValueError as e:
        print(f"harlac.py train: {e}", file=sys.stderr)
        return 1
    return 130 if trainer.stopped else 0


def eval_command(argv):
    """`python harlac.py eval RUN_DIR`: Sec. 4.3 evaluation across sea states -> eval.csv."""
    parser = Parser(prog="harlac.py eval", description="Evaluate a trained run (mean actions, "
                    "DR wind, no adversary, waves where the wind blows) at each sea state "
                    "(Sec. 4.3, Table 2; sigmas of DESIGN 8) and write eval.csv.")
    parser.add_argument("run_dir", nargs="?", help="run folder of `harlac.py train` (its checkpoint.pt)")
    add_eval_flags(parser, "all; with a held-out --wind, its battery's: "
                   + " ".join(map(str, heldout_winds.BATTERY_SEA_STATES)))
    parser.set_defaults(sea_states=None)  # a held-out wind has sea states of its own
    parser.add_argument("--wind", nargs="+", default=["dr"], choices=("dr", *heldout_winds.FAMILIES, "all"),
                        metavar="WIND", help="dr (default): the paper's DR wind at each sea state, into eval.csv; "
                        "or winds no method trains on (DESIGN 8, heldout_winds.py), into heldout.csv: "
                        f"{', '.join(heldout_winds.FAMILIES)}, or all of them; a rerun plays only the conditions "
                        "heldout.csv lacks")
    parser.add_argument("--seed", type=non_negative, default=0, help="seed of the evaluation envs (default 0)")
    parser.add_argument("--num-envs", type=count, default=64, help="scenes simulated together (default 64)")
    parser.add_argument("--policy", choices=("learned", "scripted"), default="learned",
                        help="the run's learned Team A, or the classical scripted controller")
    parser.add_argument("--out", default=None, help="where eval.csv (heldout.csv) goes (default: RUN_DIR; for "
                        "--policy scripted without RUN_DIR: results/scripted)")
    parser.add_argument("--overwrite", action="store_true", help="write over an eval.csv of other sea states, "
                        "episodes or checkpoint (without it, eval refuses; the same conditions are written again); "
                        "a heldout.csv of other episodes, checkpoint or seed, playing the asked conditions again")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if "dr" in args.wind and len(args.wind) > 1:
        parser.error("argument --wind: dr (eval.csv) and the held-out winds (heldout.csv) are two evaluations; "
                     "give one or the other")
    if args.policy == "learned":
        if not args.run_dir:
            parser.error("RUN_DIR is needed to evaluate a learned policy (or --policy scripted: the classical "
                         "controller, no run).")
        check_run_folder("eval", args.run_dir)
    import evaluation
    import runs
    from exposure import Exposure

    if args.policy == "scripted":
        from scripted import scripted_policy

        policy, out = scripted_policy, args.out or args.run_dir or os.path.join("results", "scripted")
    else:
        try:
            policy = runs.load_policy(args.run_dir)
        except (FileNotFoundError, ValueError) as e:
            fail("eval", str(e))
        out = args.out or args.run_dir
    if args.wind != ["dr"]:
        import heldout

        return heldout.command(args, policy, out)
    args.sea_states = args.sea_states or sorted(SEA_STATE_SIGMA)
    step = getattr(policy, "env_step", "scripted")  # which policy: reproduce re-evaluates a run trained further
    if not args.overwrite:
        try:
            evaluation.refuse_replacing(out, args.sea_states, evaluation.counted_episodes(args.episodes, args.num_envs),
                                        step)
        except FileExistsError as e:
            fail("eval", str(e))
    exposure = Exposure(CONTROL_DT_S)
    rows = evaluation.evaluate(policy, args.sea_states, args.episodes, args.num_envs, args.seed,
                               progress=show_progress(args), exposure=exposure)
    for r in rows:
        r["checkpoint_step"] = step
    os.makedirs(out, exist_ok=True)
    runs.write_csv(os.path.join(out, "eval.csv"), evaluation.EVAL_KEYS, rows)
    exposure.write_csv(os.path.join(out, "eval_exposure.csv"))
    print(evaluation.format_table(rows))
    print(f"wrote {os.path.join(out, 'eval.csv')}")
    return rows


def reproduce_command(argv):
    """`python harlac.py reproduce`: Sec. 5 comparison, every method x seed (``reproduce.command``)."""
    import reproduce  # its planning reads CSV files; torch loads where a checkpoint is read

    return reproduce.command(argv)


def figures_command(argv):
    """`python harlac.py figures`: every figure of the paper and its equations (figures/)."""
    parser = Parser(prog="harlac.py figures", description="Rebuild every figure (Fig. 1-3, "
                    "the equation figures, the Sec. 5.1 exposure figure) from the run folders "
                    "<method>-seed<k> under --results and from the code; see "
                    "figures/make_figures.py for the list.")
    parser.add_argument("--results", default="results", help="folder of the run folders (default results)")
    parser.add_argument("--out", default="figures", help="where the PNGs go (default figures)")
    parser.add_argument("--sweep", default=None, help="sweep.csv of `harlac.py sweep` for robustness.png "
                        "(default RESULTS/sweep.csv, where it exists)")
    parser.add_argument("--attack", nargs="+", default=None, metavar="RUN_DIR",
                        help="run folders whose attack.csv draws attack.png (default: those under --results)")
    args = parser.parse_args(argv)
    from figures import make_figures

    try:
        paths = make_figures.make_all(args.results, args.out, args.sweep, args.attack)
    except make_figures.MissingResults as e:
        print(f"harlac.py figures: {e}", file=sys.stderr)
        return 1
    print("\n".join(f"wrote {p}" for p in paths))
    return 0


def play_command(argv):
    """`python harlac.py play RUN_DIR`: watch a trained Team A catch the drone (GIF or GUI)."""
    parser = Parser(prog="harlac.py play", description="Play episodes of a run's trained "
                    "Team A (mean actions) at one sea state in the evaluation conditions, and "
                    "write an animated GIF rendered headless (TinyRenderer) or open the GUI.")
    parser.add_argument("run_dir", help="run folder of `harlac.py train` (its checkpoint.pt)")
    parser.add_argument("--sea-state", type=int, default=4, choices=sorted(SEA_STATE_SIGMA),
                        metavar="S", help="sea state, of 0 4 5 7 8 10 (default 4)")
    parser.add_argument("--episodes", type=count, default=1, help="episodes to play (default 1)")
    parser.add_argument("--seed", type=non_negative, default=0, help="seed of the scene (default 0)")
    parser.add_argument("--gif", default=None, help="GIF to write (default RUN_DIR/play.gif)")
    parser.add_argument("--first-success", action="store_true",
                        help="keep only the frames of the first successful episode (of --episodes at most)")
    parser.add_argument("--gui", action="store_true", help="show PyBullet's GUI at real time instead of a GIF")
    parser.add_argument("--overwrite", action="store_true", help="write over a GIF that shows something else "
                        "(without it, play refuses; a GIF of the same run and flags is written again)")
    args = parser.parse_args(argv)
    check_run_folder("play", args.run_dir)
    import replay
    import runs

    try:
        policy = runs.load_policy(args.run_dir)
    except (FileNotFoundError, ValueError) as e:
        fail("play", str(e))
    gif = args.gif or os.path.join(args.run_dir, "play.gif")
    condition = replay.play_condition(args.run_dir, policy.env_step, args.sea_state, args.episodes, args.seed,
                                      args.first_success)
    if not (args.gui or args.overwrite):
        try:
            replay.refuse_replacing(gif, condition)
        except FileExistsError as e:
            fail("play", str(e))
    outcomes, frames = replay.play(policy, args.sea_state, args.episodes, args.seed, args.gui, args.first_success)
    for k, (outcome, length) in enumerate(outcomes):
        print(f"episode {k}: {outcome} after {length} steps ({length * CONTROL_DT_S:.2f} s)")
    if args.gui:
        return 0
    if not frames:
        print("no successful episode to keep; try more --episodes or another --seed", file=sys.stderr)
        return 1
    path = replay.write_gif(gif, frames, condition=condition)
    print(f"wrote {path}: {len(frames)} frames")
    return 0


def wind_model_flags(args):
    """(tau_mean_s, a_max_mps2) from attack's --tau-mean and --a-max, the run's value where one is
    not given; None where neither is (the run's own wind model)."""
    if args.tau_mean is None and args.a_max is None:
        return None
    import runs
    cfg = runs.read_config(args.run_dir)
    return (cfg.wind_tau_mean_s if args.tau_mean is None else args.tau_mean,
            cfg.wind_a_max_mps2 if args.a_max is None else args.a_max)


def attack_command(argv):
    """`python harlac.py attack RUN_DIR`: how far each wind lowers a frozen Team A -> attack.csv."""
    import adversary  # the winds and defaults that name the flags, without torch (attack.py loads it)

    parser = Parser(prog="harlac.py attack", description="Play a run's Team A (mean actions) in "
                    "stage 3 at one sigma against the zero, DR, push-away and push-along-velocity "
                    "winds, the run's own learned wind and a fresh wind agent trained against it "
                    "(attack.py): attack.csv, attack_progress.csv, fresh_wind.pt.")
    parser.add_argument("run_dir", help="run folder of `harlac.py train`")
    parser.add_argument("--checkpoint", default=None, help="checkpoint to attack (default RUN_DIR/checkpoint.pt), "
                        "e.g. a checkpoint_stage3_step<n>.pt")
    parser.add_argument("--steps", type=count, default=adversary.FRESH_STEPS,
                        help=f"env steps to train the fresh wind (default {adversary.FRESH_STEPS:,})")
    parser.add_argument("--sigma", type=speed, default=None, help="Dryden sigma in m/s (default: the checkpoint's)")
    parser.add_argument("--episodes", type=count, default=adversary.ATTACK_EPISODES,
                        help=f"episodes per wind (default {adversary.ATTACK_EPISODES}); {ROUND_UP}")
    parser.add_argument("--seed", type=non_negative, default=0, help="seed of the envs and the fresh wind (default 0)")
    parser.add_argument("--num-envs", type=count, default=64, help="scenes simulated together (default 64)")
    parser.add_argument("--winds", nargs="+", choices=adversary.WINDS + adversary.MEMBER_WINDS, default=None,
                        metavar="W", help=f"winds to play, of {' '.join(adversary.WINDS)} (default: all; with "
                        "--snapshots all but fresh); or one member of a wind population alone, learned-m0 ... "
                        "fresh-m0 ... (fresh-m<k>: the fresh agent of --fresh-wind or of OUT's fresh_wind.pt)")
    parser.add_argument("--snapshots", action="store_true", help="attack each of the run's stage-3 snapshots "
                        "(snapshot_step<n>.pt) instead of one checkpoint, into one attack.csv")
    parser.add_argument("--decision-steps", type=count, default=None,
                        help="control steps the fresh wind holds each action (default: the run's wind_decision_steps)")
    parser.add_argument("--fresh-wind", default=None, help=f"a fresh agent's {adversary.FRESH_WIND} (which attack "
                        "saves beside attack.csv) to play as `fresh` instead of training one")
    parser.add_argument("--tau-mean", type=float, default=None, metavar="S",
                        help="the adversarial mean wind's filter time constant in s, for every wind but dr "
                             "(default: the run's wind_tau_mean_s; 4 for dr and baseline-ss4 runs)")
    parser.add_argument("--a-max", type=float, default=None, metavar="A",
                        help="the limit of the adversarial mean wind's change per axis in m/s^2 (default: the run's "
                             "wind_a_max_mps2; 4 for dr and baseline-ss4 runs)")
    parser.add_argument("--fresh-search", choices=WIND_SEARCHES, default=None,
                        help="how the fresh wind population searches (train --wind-search; default: the run's)")
    parser.add_argument("--fresh-search-margin", type=float, default=None, metavar="GAP",
                        help="its --wind-search-margin (default: the run's)")
    parser.add_argument("--fresh-members", type=count, default=None, metavar="K",
                        help="members of the fresh wind population (train --wind-happo members=K; default: the run's)")
    parser.add_argument("--fresh-init", choices=MEMBER_INITS, default=None,
                        help="where the fresh population's members start (train --wind-happo member_init=...; "
                             "default: the run's)")
    parser.add_argument("--fresh-mean-scale", type=float, default=None, metavar="S",
                        help="the fresh wind's mean scale (train --wind-happo mean_scale=S; default: the run's)")
    parser.add_argument("--out", default=None, help=f"where attack.csv and {adversary.FRESH_WIND} go (default RUN_DIR)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    args = parser.parse_args(argv)
    for flag, value in (("--tau-mean", args.tau_mean), ("--a-max", args.a_max), ("--fresh-mean-scale", args.fresh_mean_scale)):
        if value is not None and not value > 0:
            parser.error(f"argument {flag}: must be > 0, got {value}")
    if args.snapshots and args.checkpoint:
        parser.error("argument --snapshots: not allowed with --checkpoint (it attacks every snapshot)")
    check_run_folder("attack", args.run_dir)
    common = dict(steps=args.steps, sigma=args.sigma, episodes=args.episodes, seed=args.seed, num_envs=args.num_envs,
                  out=args.out, progress=show_progress(args), decision_steps=args.decision_steps,
                  fresh_wind=args.fresh_wind, wind_model=wind_model_flags(args), wind_search=args.fresh_search,
                  search_margin=args.fresh_search_margin, fresh_members=args.fresh_members,
                  fresh_init=args.fresh_init, fresh_mean_scale=args.fresh_mean_scale)
    import attack
    import evaluation
    try:
        if args.snapshots:
            winds = tuple(args.winds or adversary.SNAPSHOT_WINDS)
            rows, stopped = attack.attack_snapshots(args.run_dir, winds, **common)
        else:
            rows, stopped = attack.attack(args.run_dir, args.checkpoint, winds=tuple(args.winds or adversary.WINDS),
                                          **common)
    except (FileNotFoundError, ValueError) as e:
        fail("attack", str(e))
    if rows:
        print(evaluation.format_table(rows, "wind", "wind"))
        print(f"wrote {os.path.join(args.out or args.run_dir, 'attack.csv')}")
    return 130 if stopped else 0


def sweep_command(argv):
    """`python harlac.py sweep RUN_DIR...`: success over a grid of sigma x V_max -> sweep.csv."""
    return sweep.command(argv)


COMMANDS = {"train": train_command, "eval": eval_command, "reproduce": reproduce_command, "attack": attack_command,
            "sweep": sweep_command, "figures": figures_command, "play": play_command}


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] not in COMMANDS and argv[0] not in ("-h", "--help"):
        near = nearest(argv[0], list(COMMANDS))
        print(f"harlac.py: unknown command {argv[0]!r}" + (f"; did you mean {near!r}?" if near else "")
              + f" (the commands: {', '.join(COMMANDS)}; `python harlac.py --help`)", file=sys.stderr)
        return 2
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__.strip().splitlines()[0])
        print("\nusage: python harlac.py train [--help] [flags]   train a run (see `train --help`)")
        print("       python harlac.py eval RUN_DIR [--help]      evaluate it across sea states")
        print("       python harlac.py reproduce [--help]         every method x seed, then summary.csv")
        print("       python harlac.py attack RUN_DIR [--help]    how far each wind lowers a frozen Team A")
        print("       python harlac.py sweep RUN_DIR... [--help]  success over a grid of sigma x V_max")
        print("       python harlac.py figures [--help]           rebuild every figure from results/")
        print("       python harlac.py play RUN_DIR [--help]      watch a trained policy (GIF or GUI)")
        return 0
    try:
        result = COMMANDS[argv[0]](argv[1:])
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return result if isinstance(result, int) else 0


if __name__ == "__main__":
    sys.exit(main())
