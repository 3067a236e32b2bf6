"""What defines a training run: ``TrainConfig`` (saved as the run's config.json) with Appendix
B's HAPPO settings, ``hyperparameters.HAPPOConfig`` (Team A's as ``team_a_happo``; Team B's
differ where ``wind_happo`` says), and what each network reads (Sec. 3.1): the actors' inputs
and the team critics' inputs. Torch-free, so that the command line's ``--help`` can name
every setting.

| paper (Sec. 3.1)                     | code name                      | size |
|--------------------------------------|--------------------------------|------|
| drone actor, arm actor (Team A)      | ``team_a_agents``              | 23 (26), 37 -> 4, 6 |
| wind actor (Team B)                  | ``team_b_agents``              | 19 -> 3 |
| Team A critic: drone ++ arm obs      | ``critic_obs``, ``critic_dims``| 60 (62 with the clock) |
| Team B critic: wind obs              | ``critic_obs``, ``critic_dims``| 19 (21 with the clock) |
"""

import dataclasses
import difflib
import os
from dataclasses import dataclass, field

import numpy as np

import task
from constants import BASELINE_SEA_STATE, SEA_STATE_SIGMA
from curriculum import RETREAT_RULES
from hyperparameters import HAPPO_KEYS, HAPPOConfig, happo_config_from_json  # noqa: F401  (config.HAPPOConfig too)

COUNT_FIELDS = ("total_steps", "num_envs", "rollout_steps", "torch_threads", "update_threads", "checkpoint_every",
                "snapshot_every", "wind_decision_steps", "wind_search_every")
WIND_HAPPO = {"members": 3, "crowding_coef": 1.0}  # the kit's HARL-AC: Team B 3 wind agents kept apart (DESIGN 13)
OPTIONAL_KEYS = ("drone_sees_ee_velocity", "update_threads", "sigma_cap_scale", "wind_happo", "snapshot_every",
                 "sigma_rule", "retreat_rule", "wind_tau_mean_s",
                 "wind_a_max_mps2", "authority_rule", "wind_search", "wind_search_every", "wind_search_margin")  # a config.json without them: their defaults
AUTHORITY_RULES = ("fixed", "bidirectional")  # TrainConfig.authority_rule
WIND_SEARCHES = ("none", "exploit")  # TrainConfig.wind_search (search.py)


@dataclass
class TrainConfig:
    """Everything that defines a training run; saved as the run's config.json."""

    method: str = "harl-ac"  # harl-ac | dr | baseline-ss4
    seed: int = 0  # seeds the envs, torch and the update order
    total_steps: int = 20_000_000  # env steps (all envs together) to train for
    num_envs: int = 64  # scenes stepped together in one PyBullet client
    rollout_steps: int = 128  # control steps per env per iteration (T)
    out: str = ""  # run folder; default runs/<method>-seed<seed>
    torch_threads: int = 1  # one core steps PyBullet; torch is small at this batch
    # torch threads of the HAPPO update alone (the rollout keeps torch_threads). Two can speed
    # the update where a core is free; beside a job on the other core they cost little only
    # because OpenMP's threads wait passively (``openmp.py``; spinning, 18x slower). They change
    # the update's floating-point sums, so a run is repeatable only at one setting.
    # ``harlac.py train`` without the flag takes ``default_update_threads()``; a TrainConfig
    # (and every ``reproduce`` worker) keeps one.
    update_threads: int = 1
    checkpoint_every: int = 25  # iterations between rolling checkpoints
    # env steps between stage-3 snapshots (the actors alone, ``runs.actors_only``): one each time
    # the run's env steps pass a multiple of it in stage 3, for ``attack --snapshots``
    snapshot_every: int = 2_000_000
    # Implementation detail, off by default (DESIGN 3 keeps the paper's 23-D drone obs): the
    # drone's actor also reads the end effector's linear velocity from the arm's obs, so it
    # can follow a goal the waves move (see ``actor_inputs``).
    drone_sees_ee_velocity: bool = False
    # Implementation detail, on by default (Sec. 3.1 gives the critics the 60-D and 19-D
    # obs; ``--no-critic-sees-clock`` restores them): both critics also read the episode
    # clock (elapsed time and the capture hold counter, ``CatchEnv.episode_clock``), on which
    # the return depends but no obs holds. Without it, stage 3 trained at sigma about 4.5 and
    # ended under 80 % success; with it, at sigma's cap of 7 (see ``critic_obs``, RESULTS.md).
    # The actors, and so the policies as deployed, are the paper's either way.
    critic_sees_clock: bool = True
    # Implementation detail, on by default: with critics that read the clock, a time-out is
    # the terminal step of the time-limited task they learn, so no value is bootstrapped there
    # (``trainer.bootstraps_time_outs``). Off: it is bootstrapped, as for the paper's critics.
    # A config.json without the key was trained with it off.
    terminal_time_outs: bool = True
    # Implementation detail (the paper leaves the adversary's decision rate open): the wind
    # agent takes a new action at each episode's first step and every this many control
    # steps after (25: 0.5 s), and the wind model holds it in between
    # (``wind.AdversarialWind``); Team B learns at its decision steps, each reward the sum
    # over the held steps (``decisions.py``). Deciding every step, a fresh wind agent trained
    # 2 M steps against a final Team A left it 99.8 % success, above a scripted push away
    # from the goal (98.2 %); holding for 5, 10, 25 or 50 steps, 97.5, 98.8, 97.3 and 97.3 %
    # (one seed each, RESULTS.md). A config.json without the key: 1, every step, as those
    # runs were trained.
    wind_decision_steps: int = 25
    # An option, 1 by default (Table 1's sigma is the cap, DESIGN 7): the ceiling of the
    # bidirectional sigma rule in stages 2-3 as a multiple of the stage's sigma.
    sigma_cap_scale: float = 1.0
    # How sigma moves within stages 2-3 (``task.SIGMA_RULES``): "bidirectional" (Sec. 3.5, within
    # [sigma_min, sigma_max] of the adversary's win rate, 1 - the batch's success rate) or
    # "fixed" (Table 1's sigma, Sec. 4.1). "" is the method's own: bidirectional for harl-ac,
    # fixed for dr and baseline-ss4. The other two pairs are the ablation's cells
    # (``task.ABLATION_CELLS``). A config.json without the key: the method's own.
    sigma_rule: str = ""
    # An option, "literal" by default (Sec. 3.4 as written): which batches with r_bar < 0.3 make
    # the stage curriculum retreat (``curriculum.RETREAT_RULES``, ``curriculum.may_retreat``):
    # "literal", every one; "falling", only one whose success rate is below r_bar (the EMA falls);
    # "restart", as falling, and after a retreat's warm-up r_bar restarts from the lower stage's
    # first batch (r_bar := r) instead of climbing from just under 0.3.
    # A config.json without the key: literal, as every run before the option was trained.
    retreat_rule: str = "literal"
    # The adversarial wind's authority (harl-ac; Appendix A, step 1, ``wind.WindConstants``): the
    # mean wind's filter time constant tau_mean (s) and the limit of its change a_max (m/s^2).
    # With the defaults (4 s, 4 m/s^2) a held target is 56 % reached after 3.3 s, the length of a
    # successful episode; with 0.5 s and 16 m/s^2 a gust reaches 13 m/s in under a second. The DR
    # and evaluation winds do not read them. A config.json without the keys: the defaults.
    wind_tau_mean_s: float = 4.0
    wind_a_max_mps2: float = 4.0
    # How that authority is used in stages 2-3 (``AUTHORITY_RULES``): "fixed", the run's at every
    # batch; or "bidirectional", the kit's option (not the paper's): Sec. 3.5's rule moves an
    # authority level from 0 (the kit's default wind model) at each stage's start towards 1 (the
    # run's authority) while Team A wins, and back while the wind wins (``curriculum.
    # authority_update``, ``wind_constants``); sigma then holds Table 1's (``sigma_rule`` fixed),
    # so the rule regulates the difficulty the mean wind makes. A config.json without the key: fixed.
    authority_rule: str = "fixed"
    # How a population of wind agents searches (``search.WIND_SEARCHES``): "none", by its policy
    # gradient alone (the paper's); or "exploit", the kit's option (not the paper's): every
    # ``wind_search_every`` iterations of a stage with an adversary the member Team A beat most
    # often becomes a copy of the one it beat least, one axis of its mean mirrored, if their
    # success rates differ by ``wind_search_margin`` or more (``search.MemberSearch``).
    wind_search: str = "none"
    wind_search_every: int = 16
    wind_search_margin: float = 0.05
    # Team B's overrides of ``team_a_happo``: the HAPPOConfig fields in which the wind agents'
    # learning differs from Team A's (``team_happo``; ``--wind-happo KEY=VALUE ...``, which
    # replaces them all; the keys: ``HAPPO_KEYS``). Implementation detail (DESIGN 13):
    # the kit's HARL-AC trains a population of 3 wind agents kept apart by a crowding penalty,
    # ``WIND_HAPPO``, where the paper has one, which collapses to a constant corner push;
    # {"members": 1} (or {}) is the paper's single agent. Other fields: {"distribution": "beta"} for a Beta distribution inside the
    # action box (``networks.BetaActor``), {"entropy_coef": 0.06} ... DR and Baseline SS4 have
    # no wind agent: {} (None: the method's default).
    wind_happo: dict = None
    # Team A's HAPPO settings (Appendix B, Table 3), which Team B's start from; an older
    # config.json holds them as ``happo``.
    team_a_happo: HAPPOConfig = field(default_factory=HAPPOConfig)

    def __post_init__(self):
        if self.method not in task.METHODS:
            raise ValueError(f"--method must be one of {', '.join(task.METHODS)}; got {self.method!r}.")
        for name in COUNT_FIELDS:
            if getattr(self, name) < 1:
                raise ValueError(f"--{name.replace('_', '-')} must be a positive integer; got {getattr(self, name)}.")
        if self.seed < 0:
            raise ValueError(f"--seed must be a non-negative integer; got {self.seed}.")
        if not self.sigma_cap_scale >= 1.0:
            raise ValueError(f"--sigma-cap-scale must be at least 1 (Table 1's sigma is the floor of the cap); "
                             f"got {self.sigma_cap_scale}.")
        self.sigma_rule = self.sigma_rule or task.default_sigma_rule(self.method)
        if self.sigma_rule not in task.SIGMA_RULES:
            raise ValueError(f"--sigma-rule must be one of {', '.join(task.SIGMA_RULES)}; got {self.sigma_rule!r}.")
        if self.method == "baseline-ss4" and self.sigma_rule != "fixed":
            raise ValueError("--sigma-rule bidirectional needs a curriculum: baseline-ss4 trains at sea state 4's "
                             "fixed sigma; use --method harl-ac or dr.")
        if self.retreat_rule not in RETREAT_RULES:
            raise ValueError(f"--retreat-rule must be one of {', '.join(RETREAT_RULES)}; got {self.retreat_rule!r}.")
        if self.method == "baseline-ss4" and self.retreat_rule != "literal":
            raise ValueError(f"--retreat-rule {self.retreat_rule} needs a curriculum: baseline-ss4 has no stages; "
                             "use --method harl-ac or dr.")
        if self.method == "harl-ac" and self.rollout_steps < self.wind_decision_steps:
            raise ValueError(f"--rollout-steps ({self.rollout_steps}) must be at least --wind-decision-steps "
                             f"({self.wind_decision_steps}): the wind agent learns from the decisions whose held "
                             "steps lie within one rollout.")
        wind_constants(self)  # the authority must make a WindConstants
        if self.authority_rule not in AUTHORITY_RULES:
            raise ValueError(f"--authority-rule must be one of {', '.join(AUTHORITY_RULES)}; "
                             f"got {self.authority_rule!r}.")
        if self.authority_rule == "bidirectional" and (self.method != "harl-ac" or self.sigma_rule != "fixed"):
            raise ValueError("--authority-rule bidirectional moves the learned wind's authority in place of sigma: it "
                             "needs --method harl-ac and --sigma-rule fixed.")
        if self.wind_search not in WIND_SEARCHES:
            raise ValueError(f"--wind-search must be one of {', '.join(WIND_SEARCHES)}; got {self.wind_search!r}.")
        if self.wind_happo is None:
            self.wind_happo = dict(WIND_HAPPO) if self.method == "harl-ac" else {}
        if isinstance(self.team_a_happo, dict):
            self.team_a_happo = happo_config_from_json(self.team_a_happo)
        if not self.out:
            self.out = os.path.join("runs", f"{self.method}-seed{self.seed}")
        team_happo(self, "B")  # Team B's settings must make a HAPPOConfig
        if self.wind_search != "none" and (self.method != "harl-ac" or wind_members(self) < 2):
            raise ValueError(f"--wind-search {self.wind_search} moves the members of a wind population: it needs "
                             "--method harl-ac with --wind-happo members=2 or more.")

    @property
    def steps_per_iter(self):
        return self.num_envs * self.rollout_steps

    @property
    def variant(self):
        """The run's name in ``task.NAMED``: a kit variant whose fields it has (``task.VARIANT_KEYS``;
        the others at their defaults), else its method or the ablation cell it trains."""
        defaults = {k: f.default for k, f in TrainConfig.__dataclass_fields__.items()}
        defaults["wind_happo"] = WIND_HAPPO if self.method == "harl-ac" else {}  # as __post_init__ fills it
        for name, fields in task.KIT_VARIANTS.items():
            if (self.method, self.sigma_rule) == (fields["method"], fields["sigma_rule"]) and all(
                    getattr(self, k) == fields.get(k, defaults[k]) for k in task.VARIANT_KEYS):
                return name
        return task.variant_name(self.method, self.sigma_rule)


def wind_constants(cfg, level=1.0):
    """The wind model of run ``cfg`` (``wind.WindConstants``): the kit's, with the adversarial mean
    wind's authority ``wind_tau_mean_s`` and ``wind_a_max_mps2`` at ``level`` 1, the kit's default
    model at 0, and between them geometrically (tau = tau_0^(1 - g) tau_1^g, a_max likewise: the
    two ends differ by factors, 8 and 4 for 0.5 s and 16 m/s^2); a bad value is a ValueError
    naming the flag."""
    from wind import WIND  # NumPy only: --help stays light
    for name in ("wind_tau_mean_s", "wind_a_max_mps2"):
        if not getattr(cfg, name) > 0.0:
            raise ValueError(f"--{name.replace('_', '-')} must be a positive number; got {getattr(cfg, name)}.")
    g = float(level)
    return dataclasses.replace(WIND, tau_mean_s=WIND.tau_mean_s ** (1.0 - g) * float(cfg.wind_tau_mean_s) ** g,
                               a_max_mps2=WIND.a_max_mps2 ** (1.0 - g) * float(cfg.wind_a_max_mps2) ** g)


def team_happo(cfg, team):
    """The HAPPOConfig team ``team`` ("A" or "B") of run ``cfg`` learns with: the run's
    ``team_a_happo``, with ``cfg.wind_happo``'s fields replaced for Team B. An unknown field
    or a bad value is a ValueError naming ``--wind-happo`` (and the keys it takes)."""
    if team == "A" or not cfg.wind_happo:
        return cfg.team_a_happo
    unknown = [k for k in cfg.wind_happo if k not in HAPPO_KEYS]
    if unknown:
        near = [n for k in unknown for n in difflib.get_close_matches(k, HAPPO_KEYS, n=1)]
        hint = f" (did you mean {', '.join(near)}?)" if near else ""
        raise ValueError(f"--wind-happo: no key {', '.join(unknown)}{hint}; the keys (HAPPOConfig's fields): "
                         f"{', '.join(HAPPO_KEYS)}.")
    try:
        return dataclasses.replace(cfg.team_a_happo, **cfg.wind_happo)
    except ValueError as e:
        raise ValueError(f"--wind-happo {cfg.wind_happo}: {e}") from None


def train_config_from_json(d, path="config.json"):
    """A run's config.json (as a dict) as a TrainConfig, as ``--resume``, ``eval`` and
    ``reproduce`` read it; a missing, unknown or ill-typed key is a ValueError naming ``path``.

    A key that an older run's file lacks takes the meaning it had when that run was trained,
    which is not always today's default: runs without ``critic_sees_clock`` had the paper's
    critics, runs without ``wind_happo`` the paper's single wind agent; Team A's HAPPO settings
    under their older key ``happo`` are ``team_a_happo``.
    """
    d = {"critic_sees_clock": False, "terminal_time_outs": False, "wind_decision_steps": 1, "wind_happo": {}, **d}
    if "happo" in d and "team_a_happo" not in d:
        d["team_a_happo"] = d.pop("happo")
    defaults = TrainConfig()
    known = {f.name for f in dataclasses.fields(TrainConfig)}
    unknown = sorted(set(d) - known)
    missing = sorted(known - set(d) - set(OPTIONAL_KEYS))
    if unknown or missing:
        what = "; ".join(x for x in (unknown and f"unknown key(s) {', '.join(unknown)}",
                                     missing and f"missing key(s) {', '.join(missing)}") if x)
        raise ValueError(f"{path}: {what}: is it the config.json of a `harlac.py train` run?")
    for name in known - {"team_a_happo"}:
        want = type(getattr(defaults, name))
        value = d.get(name, getattr(defaults, name))
        if type(value) is not want:
            raise ValueError(f"{path}: {name} must be of type {want.__name__}; got {value!r}.")
    if not isinstance(d["team_a_happo"], dict):
        raise ValueError(f"{path}: team_a_happo must be an object of HAPPO settings; got {d['team_a_happo']!r}.")
    try:
        return TrainConfig(**d)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{path}: {str(e).removeprefix('--')}") from None


def default_update_threads(cpus=None):
    """The update's torch threads for a new ``harlac.py train`` run without ``--update-threads``:
    2 where this process may use 2 CPUs or more (``cpus``), else 1. With OpenMP's threads
    waiting passively (``openmp.py``), 2 cost an update little when another job holds the
    second core, and save part of it when the core is free (RESULTS.md, "Threads")."""
    cpus = len(os.sched_getaffinity(0)) if cpus is None else cpus
    return 2 if cpus >= 2 else 1


HELP = {
    "method": "harl-ac (learned wind adversary + bidirectional sigma), dr (stochastic wind, "
              "sigma fixed per stage) or baseline-ss4 (no curriculum, sea state 4)",
    "seed": "random seed of the envs, torch and the HAPPO agent order",
    "total_steps": "env steps to train for, all envs together",
    "num_envs": "number of scenes simulated together",
    "rollout_steps": "control steps per env per iteration; a batch is num_envs x rollout_steps",
    "out": "run folder (default runs/<method>-seed<seed>)",
    "torch_threads": "torch CPU threads (the rollout's, and the update's unless --update-threads)",
    "update_threads": "torch CPU threads of the HAPPO update alone; 2 help only where a core is free, and "
                      "they change the run's floating-point sums (a new run's default: 2 where the process may use "
                      "2 CPUs or more, else 1)",
    "checkpoint_every": "iterations between rolling checkpoints",
    "snapshot_every": "env steps between stage-3 snapshots of the actors (snapshot_step<n>.pt, for attack "
                      "--snapshots)",
    "drone_sees_ee_velocity": "an experiment, not the paper's layout: the drone's actor also reads "
                              "the end effector's linear velocity (26-D input instead of 23-D)",
    "critic_sees_clock": "both team critics also read the episode's elapsed time and capture hold "
                         "counter (62-D and 21-D inputs); --no-critic-sees-clock gives the paper's "
                         "60-D and 19-D critics",
    "terminal_time_outs": "with critics that read the clock, a time-out is terminal (no bootstrap); "
                          "--no-terminal-time-outs bootstraps it (the paper's critics always do)",
    "sigma_cap_scale": "harl-ac: the bidirectional sigma rule's ceiling in stages 2-3, as a multiple of "
                       "Table 1's sigma (default 1: Table 1's sigma is the cap)",
    "sigma_rule": "how sigma moves in stages 2-3: bidirectional (Sec. 3.5: up or down by 5 %% a batch to keep "
                  "Team A's failure rate near 30 %%, within [sigma/2, sigma] of Table 1) or fixed (Table 1's sigma, "
                  "as DR); default: the method's own (harl-ac bidirectional, dr and baseline-ss4 fixed)",
    "retreat_rule": "which batches with r_bar < 0.3 make the stage curriculum retreat (Sec. 3.4): literal, "
                    "every one (the paper's rule as written); falling, only one whose success rate is below "
                    "r_bar (the EMA falls), so that a batch that raises r_bar never demotes the team; or restart, "
                    "as falling, and after a retreat's 5-batch warm-up r_bar restarts from the lower stage's first "
                    "batch (r_bar := its success rate) instead of climbing from just under 0.3 at beta 0.02, so "
                    "that a team that masters the lower stage advances again on that batch",
    "wind_happo": "harl-ac: Team B's overrides of Team A's HAPPO settings (config.json: wind_happo beside "
                  "team_a_happo), the fields in which the wind agents learn differently, as KEY=VALUE pairs, "
                  "replacing the default (a population of 3 wind agents, env i played by member i mod 3, whose "
                  "means a crowding penalty keeps apart); members=1 is the paper's single wind agent; e.g. also "
                  "distribution=beta (a Beta policy inside the action box; the paper's is a Gaussian whose draws "
                  f"the env clips) or entropy_coef=0.06. The keys: {', '.join(HAPPO_KEYS)}",
    "wind_tau_mean_s": "harl-ac: the time constant (s) of the filter the adversarial mean wind follows its "
                       "target through (Alg. 1's tau_mean; default L / V); the DR and evaluation winds ignore it",
    "wind_a_max_mps2": "harl-ac: the limit (m/s^2) of the adversarial mean wind's change per axis (Alg. 1's "
                       "a_max); the DR and evaluation winds ignore it",
    "authority_rule": "harl-ac with --sigma-rule fixed: fixed (the run's --wind-tau-mean-s and --wind-a-max-mps2 "
                      "at every batch) or bidirectional (an option, not the paper's: Sec. 3.5's rule moves the wind's "
                      "authority from the default model at each stage's start towards the run's, 0.05 of the way a "
                      "batch, up while Team A wins and down while the wind does)",
    "wind_search": "harl-ac with a wind population: none (each member searches by its policy gradient alone) or "
                   "exploit (an option, not the paper's: every --wind-search-every iterations of a stage with an "
                   "adversary the member Team A beats most often becomes a copy of the one it beats least, one axis "
                   "of its mean mirrored; search.py)",
    "wind_search_every": "iterations between the wind population's exploit / explore checks (--wind-search exploit)",
    "wind_search_margin": "the least gap in Team A's success between the weakest and the hardest wind member for "
                          "--wind-search exploit to replace the weakest",
    "wind_decision_steps": "the wind agent takes a new action every this many control steps (and at "
                           "each episode's start) and holds it in between; 1: every step",
}

EE_VEL_DIM = task.ARM_OBS["ee_lin_vel"].stop - task.ARM_OBS["ee_lin_vel"].start
BASELINE_STAGE, BASELINE_SIGMA = 3, SEA_STATE_SIGMA[BASELINE_SEA_STATE]  # DESIGN 7: DR wind with waves
CLOCK_DIM = 2  # CatchEnv.episode_clock: elapsed steps / 250, hold counter / 150


def team_a_agents(drone_sees_ee_velocity=False):
    """Team A's actors as name -> (input size, action size)."""
    drone_in = task.DRONE_OBS_DIM + (EE_VEL_DIM if drone_sees_ee_velocity else 0)
    return {"drone": (drone_in, task.DRONE_ACT_DIM), "arm": (task.ARM_OBS_DIM, task.ARM_ACT_DIM)}


def team_b_agents(members=1):
    """Team B's actor as name -> (input size, action size): the 19-D wind obs, and for a
    population of ``members`` > 1 wind agents the one-hot member columns (``with_member``)."""
    return {"wind": (task.WIND_OBS_DIM + (members if members > 1 else 0), task.WIND_ACT_DIM)}


def wind_members(cfg):
    """How many wind agents run ``cfg`` trains: Team B's ``HAPPOConfig.members`` (1: the paper's)."""
    return team_happo(cfg, "B").members


def with_member(wind_obs, members, member=None):
    """The wind obs (..., N, 19) followed by a one-hot of each env's population member, env i
    played by member i % ``members``, or every env by ``member`` (..., N, 19 + members); as it
    is for one member.

    Implementation detail (Vinitsky et al. 2020 draw an adversary per episode): a fixed member
    per env gives each member the same share of every batch, N / members envs, and its own
    episodes, without a draw to carry through resets and checkpoints.
    """
    if members == 1:
        return wind_obs
    n = wind_obs.shape[-2]
    onehot = np.eye(members)[np.arange(n) % members if member is None else np.full(n, member)]  # (N, members)
    return np.concatenate([wind_obs, np.broadcast_to(onehot, (*wind_obs.shape[:-1], members))], axis=-1)


def actor_inputs(obs, drone_sees_ee_velocity=False, members=1):
    """What each actor reads: its own obs (DESIGN 3), or, with ``drone_sees_ee_velocity``,
    the drone's 23-D obs followed by the arm's observed end-effector velocity (3).

    Why the option exists: in stage 3 the waves move the goal (heave std 0.37 m at sigma 7),
    and a memoryless actor that sees only the goal's position cannot lead it. The scripted
    controller goes from 36 % to 84 % success at sigma 7 with waves when it tracks the goal's
    velocity (``python -m experiments.goal_velocity``). The critics are unchanged: Team A's
    already sees the arm's obs. A population of ``members`` wind agents reads ``with_member``.
    """
    out = obs if members == 1 else {**obs, "wind": with_member(obs["wind"], members)}
    if not drone_sees_ee_velocity:
        return out
    drone = np.concatenate([obs["drone"], obs["arm"][..., task.ARM_OBS["ee_lin_vel"]]], axis=-1)
    return {**out, "drone": drone}


def critic_dims(critic_sees_clock=False, members=1):
    """Input sizes of the team critics: 60 and 19 (Sec. 3.1), each + 2 with the clock; Team B's
    + the one-hot member columns of a population."""
    extra = CLOCK_DIM if critic_sees_clock else 0
    return {"A": task.DRONE_OBS_DIM + task.ARM_OBS_DIM + extra, "B": team_b_agents(members)["wind"][0] + extra}


def critic_obs(obs, clock=None, members=1):
    """Sec. 3.1: Team A's critic sees drone ++ arm (60-D); Team B's the wind obs (19-D).

    Arrays (N, obs) or stacked over a rollout (T, N, obs). With ``clock`` ((..., 2),
    ``CatchEnv.episode_clock``) both also see the episode clock.
    Why the option exists: a catch pays the magnet bonus after 150 consecutive steps in the
    sphere, so the value of a state inside it depends on how long the hold has lasted (0.99^150
    = 0.22 of the bonus at its start, 0.99 at its end) and on the time left, and neither is in
    any obs. Without them the critic averages over holds, and a step that breaks a long hold
    looks little worse than one that breaks a short one. In the seed-0 runs every timed-out
    episode had been inside the sphere and broken its hold (``python -m experiments.timeouts``).
    Team B's critic of a population also reads each env's member (``with_member``).
    """
    out = {"A": np.concatenate([obs["drone"], obs["arm"]], axis=-1), "B": with_member(obs["wind"], members)}
    if clock is None:
        return out
    return {k: np.concatenate([v, clock], axis=-1) for k, v in out.items()}
