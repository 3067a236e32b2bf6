"""Training (Sec. 3.4-3.5, 4.1-4.2, Appendix B): the loop that ``python harlac.py train`` runs.

``harl-ac`` trains Team A (drone + arm) with HAPPO against the learned wind (Team B) under
the 4-stage curriculum and the bidirectional sigma curriculum; ``dr`` replaces the wind agent
by the stochastic two-process Dryden wind with sigma fixed per stage (Sec. 4.1);
``baseline-ss4`` trains with no curriculum in the sea-state-4 conditions (DESIGN 7).
``--sigma-rule`` swaps the two sigma rules between harl-ac and dr: the 2 x 2 ablation's cells.

``train`` runs one run to its budget: ``trainer.Trainer``'s iterations (rollout, update,
curricula), a progress.csv row each, checkpoints, stage-3 snapshots, Ctrl-C handling.
"""

import os
import signal
import time

from tqdm import tqdm

import runs
from progress import TRANSITION_KEYS, progress_keys, progress_row
from trainer import SNAPSHOT_STAGE, Trainer, bootstraps_time_outs, on_decisions, passes_multiple  # noqa: F401


class StopRequest:
    """SIGINT handler: the first Ctrl-C asks to stop after the current iteration (which is then
    saved); a second one stops at once, keeping the last checkpoint as it is."""

    def __init__(self):
        self.requested = False

    def __call__(self, signum, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True


def train(cfg, resume=False, progress=True, overwrite=False, stop_when=None):
    """Train one run to ``cfg.total_steps``; returns the Trainer. Ctrl-C saves and stops
    (``trainer.stopped`` is then True), keeping what ``--resume`` needs, and so does
    ``stop_when(trainer)`` turning true after an iteration (an experiment's own end); a run
    that reaches its budget keeps a policy-only checkpoint.pt."""

    if not resume:
        runs.prepare_run_folder(cfg.out, overwrite)
    trainer = Trainer(cfg)
    ckpt = os.path.join(cfg.out, "checkpoint.pt")
    wall_before = 0.0  # the run's own clock: a resumed run carries on from its kept rows' time
    if resume:
        trainer.resume_from(ckpt)
        last = trainer.iteration
        kept = runs.truncate_csv(os.path.join(cfg.out, "progress.csv"), lambda r: int(r["iteration"]) <= last)
        wall_before = float(kept[-1]["wall_s"]) if kept else 0.0
        runs.truncate_csv(os.path.join(cfg.out, "transitions.csv"),
                          lambda r: int(r["env_step"]) <= trainer.env_step)
    runs.write_config(cfg)
    if not os.path.exists(os.path.join(cfg.out, "transitions.csv")):  # a header, even if no stage changes
        with open(os.path.join(cfg.out, "transitions.csv"), "w") as f:
            f.write(",".join(TRANSITION_KEYS) + "\n")
    obs = trainer.env.set_stage(trainer.stage, trainer.sigma)
    bar = tqdm(total=cfg.total_steps, initial=min(trainer.env_step, cfg.total_steps), unit="step",
               unit_scale=True, disable=not progress, dynamic_ncols=True)
    header = (f"{'iter':>6} {'env_step':>11} {'stage':>5} {'sigma':>6} {'r_bar':>5} {'succ':>5} "
              f"{'crash':>5} {'tmout':>5} {'r_A':>7} {'steps/s':>8}")
    bar.write(header)
    start = time.perf_counter()
    steps_at_start = trainer.env_step
    stop = StopRequest()
    previous_handler = signal.signal(signal.SIGINT, stop)
    try:
        while trainer.env_step < cfg.total_steps and not stop.requested and not (stop_when and stop_when(trainer)):
            t0 = time.perf_counter()
            batch, outcomes, logs, next_obs = trainer.iterate(obs)
            changes, reset_obs = trainer.advance_curriculum(outcomes)
            obs = next_obs if reset_obs is None else reset_obs
            row = progress_row(trainer, batch, logs, outcomes, time.perf_counter() - t0,
                               wall_before + time.perf_counter() - start)
            runs.append_csv(os.path.join(cfg.out, "progress.csv"), progress_keys(cfg), row)
            for change in changes:
                runs.append_csv(os.path.join(cfg.out, "transitions.csv"), TRANSITION_KEYS, change)
                trainer.save(f"checkpoint_stage{change['to_stage']}_step{change['env_step']}.pt", policy_only=True)
            if changes or trainer.iteration % cfg.checkpoint_every == 0:
                trainer.save("checkpoint.pt")
            if trainer.stage == SNAPSHOT_STAGE and passes_multiple(trainer.env_step, cfg.steps_per_iter,
                                                                   cfg.snapshot_every):
                trainer.save_snapshot()
            bar.update(cfg.steps_per_iter)
            bar.set_postfix_str(f"stage {row['stage']} S/C/T {row['success']:.2f}/{row['crash']:.2f}/"
                                f"{row['timeout']:.2f} sigma {row['sigma']:.2f}")
            bar.write(f"{row['iteration']:>6} {row['env_step']:>11,} {row['stage']:>5} {row['sigma']:>6.2f} "
                      f"{row['r_bar']:>5.2f} {row['success']:>5.2f} {row['crash']:>5.2f} "
                      f"{row['timeout']:>5.2f} {row['r_A']:>7.3f} {row['steps_per_s']:>8,.0f}")
        trainer.stopped = trainer.env_step < cfg.total_steps
        trainer.save("checkpoint.pt", policy_only=not trainer.stopped)  # a finished run: the policy only
        if stop.requested:
            bar.write(f"interrupted: saved the last complete iteration ({trainer.iteration}) to {ckpt}; "
                      f"continue with --resume {cfg.out}")
    except KeyboardInterrupt:
        bar.write(f"stopped at once: {ckpt} keeps its last save; --resume continues from there")
        raise
    finally:
        signal.signal(signal.SIGINT, previous_handler)
        bar.close()
        trainer.env.close()
    elapsed = time.perf_counter() - start
    print(f"run folder {cfg.out}: {trainer.env_step:,} env steps, stage {trainer.stage}, "
          f"{(trainer.env_step - steps_at_start) / max(elapsed, 1e-9):,.0f} steps/s over {elapsed / 60:.1f} min")
    return trainer
