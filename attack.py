"""How far can a wind the rules allow lower a frozen Team A's success? (Sec. 3.2, 3.5)

HARL-AC's claim rests on Team B, the learned wind, finding Team A's weaknesses. ``python
harlac.py attack RUN_DIR`` measures it: Team A plays its mean actions in stage 3 at one sigma
(waves on), against each of these winds, on the same seeds and episode counts:

| wind                  | what blows                                                        |
|-----------------------|-------------------------------------------------------------------|
| ``zero``              | the adversarial wind model with a zero action: Dryden turbulence only |
| ``dr``                | the two-process DR wind of the evaluation (Sec. 4.1)             |
| ``push-away``         | action = -3 unit(goal_delta): saturated away from the goal        |
| ``push-along-velocity`` | action = 3 unit(drone_lin_vel): saturated along the drone's motion |
| ``corner+++`` ... ``corner---`` | one corner of the action box held (actions +-1 by sign pattern x y z): a constant push |
| ``worst-corner``      | not played: the corner row that left Team A the least success, named in ``corner`` |
| ``learned``           | the run's own wind actor at its mean (harl-ac runs only)          |
| ``fresh``             | a new wind agent trained ``--steps`` against the frozen Team A with the kit's HAPPO, then played at its mean |
| ``learned-m<k>``, ``fresh-m<k>`` | member k of a wind population alone in every env, at its mean (asked for by name; ``learned`` and ``fresh`` play env i by member i % K) |

A constant corner is what a collapsed wind agent blows (``adversary.py``); a Team A that
trained against one corner may still be open to another. ``attack_snapshots`` plays the
winds but the fresh one against each of a run's stage-3 snapshots (``train.py``).

Every row names its checkpoint (``checkpoint_step``) and sigma: a new row replaces only the
row of the same wind, checkpoint and sigma in attack.csv, and the others are kept
(``attack_rows.merge_rows``), so an attack of other winds or of a snapshot adds to the file.

The scripted winds act every control step; the learned and fresh agents decide at the rate
they learn at (``TrainConfig.wind_decision_steps``, the run's unless ``--decision-steps``).
Every wind but ``dr`` blows through the adversarial wind model, under the authority the run
was trained with (``TrainConfig.wind_tau_mean_s``, ``wind_a_max_mps2``; the defaults for a dr
or baseline-ss4 run) or one named by ``--tau-mean`` and ``--a-max``, so that every method's
Team A can be attacked under the same physics; each row names it (``tau_mean_s``, ``a_max_mps2``).

A scripted wind is a one-line rule that knows nothing of the policy it plays against; a
learner that does not get at least as far as the best of them has not learned to attack.

| symbol                     | code name                 | units |
|----------------------------|---------------------------|-------|
| unit(v) = v / norm(v)      | ``unit``                  | -     |
| wind action (before the clip to [-1, 1]) | ``push_away``, ``push_along_velocity`` | - |
"""

import dataclasses
import math
import os
import signal
import time

import numpy as np
import torch
from tqdm import tqdm

import adversary
import catch_env as ce
from adversary import ATTACK_EPISODES, FRESH_STEPS, FRESH_WIND, REPORTED_WINDS, SNAPSHOT_WINDS, WINDS, WORST_CORNER
import runs
from attack_rows import merge_rows, missing_snapshot_winds, run_authority
from config import TrainConfig, team_b_agents, team_happo, with_member
from evaluation import EVAL_STAGE, play_in_stage3
from happo import load_fitting
from population import make_actor
from progress import SEARCH_KEYS, adversary_row
from train import StopRequest, Trainer
from wind import WIND

ATTACK_STAGE = EVAL_STAGE  # the full task: waves on (Table 1)
PUSH_GAIN = 3.0  # a scripted wind's raw action: 3 x a unit vector, so its large components saturate
ATTACK_KEYS = ("method", "wind", "corner", "sigma", "tau_mean_s", "a_max_mps2", "decision_steps", "episodes", "success", "crash", "timeout", "capture_time_s",
               *(f"crash_{c}" for c in ce.CRASH_CAUSES[1:]), *adversary.PLAYED_KEYS, "checkpoint_step")
ATTACK_PROGRESS_KEYS = ("iteration", "env_step", "success", "crash", "timeout", "episodes", *adversary.DIAGNOSTIC_KEYS,
                        "wind_policy_loss", "wind_entropy", "wind_approx_kl", "value_loss_B", "steps_per_s", "wall_s",
                        *SEARCH_KEYS)


def unit(v):
    """Rows of v scaled to length 1, (N, 3); a zero row stays zero."""
    norm = np.linalg.norm(v, axis=1, keepdims=True)
    return np.divide(v, norm, out=np.zeros_like(v, dtype=float), where=norm > 0)


def push_away(obs):
    """The scripted wind that blows the drone away from the goal: -3 unit(goal_delta), (N, 3)."""
    return -PUSH_GAIN * unit(obs["wind"][:, ce.WIND_OBS["goal_delta"]])


def push_along_velocity(obs):
    """The scripted wind that blows along the drone's motion: 3 unit(drone_lin_vel), (N, 3)."""
    return PUSH_GAIN * unit(obs["wind"][:, ce.WIND_OBS["drone_lin_vel"]])


def zero_wind(obs):
    return np.zeros((len(obs["wind"]), ce.WIND_ACT_DIM))


def actor_wind(actor, member=None):
    """A wind actor played at its mean: obs -> wind action (N, 3), env i by member i % K of a
    population of K (``actor_members``), or by ``member`` alone in every env; ``wind.means``
    keeps every mean it gave, for ``adversary.played_state``."""
    members = actor_members(actor)

    def wind(obs):
        inputs = torch.as_tensor(with_member(obs["wind"], members, member), dtype=torch.float32)
        mean = actor.sample(inputs, deterministic=True).numpy()
        wind.means.append(mean)
        return mean
    wind.means, wind.members = [], members
    return wind


def actor_members(actor):
    """K of a population of wind agents (``population.PopulationActor``), 1 for one agent."""
    return getattr(actor, "k", 1)


def play_wind(team_a, wind, sigma, episodes, num_envs, seed, on_step=None, decision_steps=1, wind_constants=None):
    """Team A's rates at ``sigma`` in stage 3 against one wind: a function obs -> wind action,
    or ``"dr"`` for the DR wind; the wind model (``wind_constants``, default ``wind.WIND``) holds
    each action ``decision_steps`` steps. Returns play_counted's row."""
    method = "dr" if wind == "dr" else "harl-ac"

    def policy(obs):
        actions = team_a(obs)
        if method == "harl-ac":
            actions["wind"] = wind(obs)
        return actions

    return play_in_stage3(policy, sigma, episodes, num_envs, seed, method, wind_constants=wind_constants,
                          wind_decision_steps=decision_steps, on_step=on_step)


def train_fresh_wind(run_dir, checkpoint, sigma, steps, num_envs, seed, progress_csv=None, progress=True, stop=None,
                     happo_overrides=None, terminal_time_outs=True, decision_steps=None, wind_model=None,
                     wind_search=None, search_margin=None):
    # A Trainer for the wind alone: its own Team A is replaced by the run's, which only acts.
    """A new wind agent trained with HAPPO (Team B's PPO and critic, the run's HAPPOConfig and
    critic inputs) against the run's Team A, frozen at its mean actions, in stage 3 at a fixed
    sigma (no curriculum). ``happo_overrides``: HAPPOConfig fields the fresh agent learns with
    instead of the run's (an experiment's variants); ``terminal_time_outs``: the time-out rule
    of its critic (today's default, whatever the run was trained with); ``decision_steps``: its
    decision rate (default: the run's); ``wind_model``: the authority (tau_mean_s, a_max_mps2) it
    blows under (default: the run's); ``wind_search``: its population's search (``search.py``;
    default: the run's, none for a run without a wind population) and ``search_margin`` its
    margin (default: the run's). Returns (the wind actor, the rows of its learning curve);
    each row also goes to ``progress_csv`` as it is made."""
    run_cfg = runs.read_config(run_dir)
    decision_steps = run_cfg.wind_decision_steps if decision_steps is None else decision_steps
    tau_mean_s, a_max_mps2 = run_authority(run_dir) if wind_model is None else wind_model
    cfg = TrainConfig(method="harl-ac", seed=seed, num_envs=num_envs, total_steps=steps, rollout_steps=run_cfg.rollout_steps,
                      out=os.path.dirname(progress_csv or "") or ".",  # nothing is saved there
                      drone_sees_ee_velocity=run_cfg.drone_sees_ee_velocity,
                      critic_sees_clock=run_cfg.critic_sees_clock, terminal_time_outs=terminal_time_outs,
                      wind_decision_steps=decision_steps, wind_tau_mean_s=tau_mean_s, wind_a_max_mps2=a_max_mps2,
                      wind_search=wind_search or (run_cfg.wind_search if run_cfg.method == "harl-ac" else "none"),
                      wind_search_every=run_cfg.wind_search_every, wind_search_margin=run_cfg.wind_search_margin if search_margin is None else search_margin,
                      team_a_happo=run_cfg.team_a_happo,
                      wind_happo={**run_cfg.wind_happo, **(happo_overrides or {})})
    trainer = Trainer(cfg)
    trainer.teams["A"] = runs.load_team(run_dir, "A", checkpoint)[0]
    trainer.frozen, trainer.curriculum = {"A"}, None
    trainer.stage, trainer.sigma = ATTACK_STAGE, sigma
    obs = trainer.env.set_stage(ATTACK_STAGE, sigma)
    if progress_csv and os.path.exists(progress_csv):
        os.remove(progress_csv)
    rows = []
    bar = tqdm(total=steps, unit="step", unit_scale=True, disable=not progress, desc="fresh wind")
    start = time.perf_counter()
    try:
        while trainer.env_step < steps and not (stop and stop.requested):
            t0 = time.perf_counter()
            batch, outcomes, logs, obs = trainer.iterate(obs)
            window = trainer.window  # the last WINDOW_EPISODES episodes
            rates = np.array([o[:3] for o in window], dtype=float).mean(0) if window else np.full(3, math.nan)
            row = {"iteration": trainer.iteration, "env_step": trainer.env_step, "success": rates[0],
                   "crash": rates[1], "timeout": rates[2], "episodes": len(outcomes),
                   **adversary_row(trainer, batch), **logs, **trainer.search_log,
                   "steps_per_s": cfg.steps_per_iter / (time.perf_counter() - t0), "wall_s": time.perf_counter() - start}
            rows.append(row)
            if progress_csv:
                runs.append_csv(progress_csv, ATTACK_PROGRESS_KEYS, row)
            bar.update(cfg.steps_per_iter)
            bar.set_postfix_str(f"Team A success {row['success']:.2f}, wind saturated {row['wind_saturated']:.2f}")
    finally:
        bar.close()
        trainer.env.close()
    return trainer.teams["B"].actors["wind"], rows


def fresh_overrides(members, run_members, member_init=None, mean_scale=None):
    """The fresh wind's HAPPOConfig fields that differ from the run's Team B (None: none)."""
    overrides = {**({"members": members} if members != run_members else {}),
                 **({"member_init": member_init} if member_init else {}),
                 **({"mean_scale": float(mean_scale)} if mean_scale is not None else {})}
    return overrides or None


def save_fresh_wind(actor, path, **facts):
    """The fresh wind's actor and how it was trained (env_step: its steps; seed, sigma, decision_steps...)."""
    return runs.save_checkpoint({"wind": actor.state_dict(), **facts}, path)


def load_fresh_wind(path, happo):
    """(actor, facts) of a ``save_fresh_wind`` file; ``happo``: Team B's HAPPOConfig of the run
    (``config.team_happo``), its members and mean scale replaced by the file's (``attack --fresh-members``,
    ``--fresh-mean-scale``)."""
    state = runs.load_checkpoint(path)
    happo = dataclasses.replace(happo, members=int(state.get("members", happo.members)),
                                mean_scale=float(state.get("mean_scale", happo.mean_scale)))
    actor = make_actor(*team_b_agents(happo.members)["wind"], happo)
    load_fitting(lambda: actor.load_state_dict(state.pop("wind")), path)
    return actor, state


def member_actor(member, run_dir, checkpoint, run_cfg, trained=None, fresh_wind=None, out=None):
    """(actor, decision steps) of a member wind (``adversary.member_wind``): the run's learned
    wind, or the fresh agent this call trained (``trained``), else ``fresh_wind``, else the
    ``fresh_wind.pt`` in ``out``."""
    agent, k = member
    if agent == "learned":
        return runs.load_team(run_dir, "B", checkpoint)[0].actors["wind"], run_cfg.wind_decision_steps
    if trained:
        return trained
    path = fresh_wind or os.path.join(out, FRESH_WIND)
    if not os.path.exists(path):
        raise FileNotFoundError(f"--winds {agent}-m{k}: no fresh agent to play: {path} does not exist "
                                "(play `fresh` first, or give --fresh-wind)")
    actor, facts = load_fresh_wind(path, team_happo(run_cfg, "B"))
    return actor, int(facts["decision_steps"])


def attack(run_dir, checkpoint=None, steps=FRESH_STEPS, sigma=None, episodes=ATTACK_EPISODES, seed=0, num_envs=64,
           winds=WINDS, out=None, progress=True, decision_steps=None, fresh_wind=None, wind_model=None, wind_search=None,
           search_margin=None, fresh_members=None, fresh_init=None, fresh_mean_scale=None):
    """Play every wind of ``winds`` against the run's frozen Team A; write ``attack.csv`` (and the
    fresh agent's ``attack_progress.csv`` and ``fresh_wind.pt``) in ``out`` (default: the run
    folder). Returns the rows. ``decision_steps``: the fresh agent's decision rate (default: the
    run's); ``fresh_wind``: a saved fresh agent to play instead of training one (its own decision
    rate); ``wind_model``: the adversarial wind's authority (tau_mean_s, a_max_mps2), default the
    run's own; ``wind_search``, ``search_margin``: the fresh population's search
    (``train_fresh_wind``); ``fresh_members``: the fresh population's size (default: the run's
    wind's; a fresh agent of ``fresh_wind`` has its own); ``fresh_init``: where its members start
    (``HAPPOConfig.member_init``; default: the run's), ``fresh_mean_scale`` its ``HAPPOConfig.mean_scale``
    (default: the run's). A Ctrl-C stops after the current part,
    keeping the rows already played."""
    run_cfg = runs.read_config(run_dir)
    wind_model = run_authority(run_dir) if wind_model is None else tuple(map(float, wind_model))
    constants = dataclasses.replace(WIND, tau_mean_s=wind_model[0], a_max_mps2=wind_model[1])
    run_hold, run_method = run_cfg.wind_decision_steps, run_cfg.method
    run_b = team_happo(run_cfg, "B")  # the run's wind: a population of wind agents if members > 1
    run_cfg_members = run_b.members
    if fresh_wind:
        fresh_members = int(runs.load_checkpoint(fresh_wind).get("members", run_cfg_members))
    fresh_members = run_cfg_members if fresh_members is None else int(fresh_members)
    members_of = {"learned": run_cfg_members, "fresh": fresh_members}
    fresh_hold = run_hold if decision_steps is None else decision_steps
    checkpoint = checkpoint or os.path.join(run_dir, "checkpoint.pt")
    team_a_policy = runs.load_policy(run_dir, checkpoint=checkpoint)
    state = runs.load_checkpoint(checkpoint)
    sigma = float(state["sigma"]) if sigma is None else float(sigma)
    for agent, k in filter(None, map(adversary.member_wind, winds)):
        if k >= members_of[agent]:
            whose = "the run's" if agent == "learned" else "the fresh"
            raise ValueError(f"--winds {agent}-m{k}: {whose} wind population has {members_of[agent]} member(s), "
                             f"{agent}-m0 to -m{members_of[agent] - 1}" if members_of[agent] > 1 else
                             f"--winds {agent}-m{k}: {whose} wind is one agent (members=1): play `{agent}`")
    own = [w for w in winds if w == "learned" or (adversary.member_wind(w) or ("",))[0] == "learned"]
    if own and "B" not in state["teams"]:
        winds = tuple(w for w in winds if w not in own)  # dr and baseline-ss4 runs have no wind agent
        print(f"{checkpoint} has no wind agent (a {run_method} run): no `learned` row")
    if int(state["stage"]) < ATTACK_STAGE and sigma == 0.0:
        print(f"{checkpoint} is a stage-{state['stage']} checkpoint (sigma 0): its winds blow without turbulence; "
              "give --sigma to attack it at a sea state's")
    fresh = f", a fresh wind agent trained {steps:,} steps" if "fresh" in winds and not fresh_wind else ""
    print(f"attack {checkpoint}: {len(winds)} wind(s) at sigma {sigma:g}, {episodes} episodes each{fresh}, "
          f"wind model tau_mean {wind_model[0]:g} s, a_max {wind_model[1]:g} m/s^2", flush=True)
    out = out or run_dir
    os.makedirs(out, exist_ok=True)
    scripted = {"zero": zero_wind, "dr": "dr", "push-away": push_away, "push-along-velocity": push_along_velocity}
    path = os.path.join(out, "attack.csv")
    kept = runs.read_csv(path) if os.path.exists(path) else []
    rows, stop = [], StopRequest()
    trained = None  # (actor, decision steps) of the fresh agent trained by this call
    previous = signal.signal(signal.SIGINT, stop)
    try:
        for name in winds:
            if stop.requested:
                break
            hold = {"learned": run_hold, "fresh": fresh_hold}.get(name, 1)
            member = adversary.member_wind(name)
            if member:
                actor, hold = member_actor(member, run_dir, checkpoint, run_cfg, trained, fresh_wind, out)
                wind = actor_wind(actor, member[1])
            elif name == "learned":
                wind = actor_wind(runs.load_team(run_dir, "B", checkpoint)[0].actors["wind"])
            elif name == "fresh" and fresh_wind:
                actor, facts = load_fresh_wind(fresh_wind, run_b)
                hold = int(facts["decision_steps"])
                wind = actor_wind(actor)
            elif name == "fresh":
                actor, _ = train_fresh_wind(run_dir, checkpoint, sigma, steps, num_envs, seed,
                                            os.path.join(out, "attack_progress.csv"), progress, stop,
                                            decision_steps=fresh_hold, wind_model=wind_model, wind_search=wind_search,
                                            search_margin=search_margin,
                                            happo_overrides=fresh_overrides(fresh_members, run_cfg_members, fresh_init,
                                                                            fresh_mean_scale))
                if stop.requested:
                    break
                save_fresh_wind(actor, os.path.join(out, FRESH_WIND), env_step=steps, seed=seed, sigma=sigma,
                                decision_steps=fresh_hold, tau_mean_s=wind_model[0], a_max_mps2=wind_model[1],
                                wind_search=wind_search or "", search_margin=search_margin, members=fresh_members,
                                member_init=fresh_init or run_b.member_init,
                                mean_scale=run_b.mean_scale if fresh_mean_scale is None else float(fresh_mean_scale),
                                checkpoint=checkpoint,
                                checkpoint_step=team_a_policy.env_step)
                trained = actor, fresh_hold
                wind = actor_wind(actor)
            elif name in adversary.CORNERS:
                wind = adversary.corner_wind(name)
            else:
                wind = scripted[name]
            quota = math.ceil(episodes / num_envs) * num_envs
            with tqdm(total=quota, unit="episode", disable=not progress, desc=name) as bar:
                r = play_wind(team_a_policy, wind, sigma, episodes, num_envs, seed, bar.update, hold, constants)
            played = adversary.played_state(np.stack(wind.means), 1 if member else wind.members) \
                if hasattr(wind, "means") else {}
            rows.append({"method": run_cfg.variant, "wind": name, "corner": "", "sigma": sigma,
                         "tau_mean_s": wind_model[0], "a_max_mps2": wind_model[1], "decision_steps": hold,
                         **r, **played, "checkpoint_step": team_a_policy.env_step})
            runs.write_csv(path, ATTACK_KEYS, merge_rows(kept, rows))
            if not progress:  # no bars (not a terminal): a line a wind
                print(f"  {name}: success {r['success']:.3f}, crash {r['crash']:.3f}, timeout {r['timeout']:.3f}",
                      flush=True)
    finally:
        signal.signal(signal.SIGINT, previous)
    if stop.requested:
        print(f"interrupted: {os.path.join(out, 'attack.csv')} keeps the {len(rows)} wind(s) played")
    return rows, stop.requested


def attack_snapshots(run_dir, winds=SNAPSHOT_WINDS, **kw):
    """``attack`` of each of the run's stage-3 snapshots in turn (``runs.snapshots``), into one
    attack.csv (a row per snapshot x wind; ``kw``: attack's other arguments). A snapshot's winds
    already in attack.csv at that sigma and number of episodes are not played again, so a
    stopped attack goes on where it stopped. Returns (rows, stopped)."""
    found = runs.snapshots(run_dir)
    if not found:
        print(f"{run_dir} has no snapshot_step<n>.pt, nothing to attack: a run saves one every snapshot_every env "
              "steps of stage 3 (train --snapshot-every)")
    missing = missing_snapshot_winds(run_dir, kw.get("sigma"), kw.get("episodes", ATTACK_EPISODES), winds=winds,
                                     wind_model=kw.get("wind_model"),
                                     out=kw.get("out"))
    rows = []
    for path in found:
        todo = tuple(missing.get(runs.snapshot_step(path), ()))
        if not todo:
            print(f"{path}: every wind asked is in attack.csv already")
            continue
        played, stopped = attack(run_dir, checkpoint=path, winds=todo, **kw)
        rows += played
        if stopped:
            return rows, True
    return rows, False

