"""Sec. 3.4-3.5 and Table 1: the 4-stage curriculum and the bidirectional sigma curriculum.

Three pieces, read in this order:

1. ``STAGES``: Table 1 as data (one frozen ``Stage`` row per stage).
2. Stage progression (Sec. 3.4): an asymmetric EMA of the success rate over batches of 512
   finished episodes; advance at r_bar > 0.6, retreat at r_bar < 0.3, and a 5-batch warm-up
   without EMA updates after every transition. ``StageCurriculum`` holds the state; its
   ``retreat_rule`` (``RETREAT_RULES``) is the paper's literal retreat, the option of
   retreating only on a falling EMA (``may_retreat``), or that option with an EMA that
   restarts from the lower stage's first batch after a retreat's warm-up.
3. Bidirectional sigma update (Sec. 3.5): the Dryden sigma is scaled by (1 +- eta) to keep
   the adversary's win rate near 30 %, clamped to the stage's [sigma_min, sigma_max].

| paper symbol          | code name                          | units      |
|-----------------------|------------------------------------|------------|
| N_batch               | ``BATCH_EPISODES``                 | episodes   |
| r_t                   | ``r`` (success rate of one batch)  | fraction   |
| r_bar_t               | ``r_bar``                          | fraction   |
| beta (0.02 / 0.10)    | ``BETA_UP`` / ``BETA_DOWN``        | -          |
| 0.6 / 0.3             | ``ADVANCE_THRESHOLD`` / ``RETREAT_THRESHOLD`` | fraction |
| 5-batch warm-up       | ``WARMUP_BATCHES``                 | batches    |
| sigma                 | ``Stage.sigma``, ``sigma``         | m/s        |
| T_adv, delta, eta     | ``ADV_TARGET``, ``ADV_BAND``, ``SIGMA_ETA`` | -   |
| R_adv                 | ``adv_win_rate``                   | fraction   |
| sigma_min, sigma_max  | ``Stage.sigma_min``, ``Stage.sigma_max`` | m/s  |
"""

from dataclasses import dataclass

import numpy as np

NUM_STAGES = 4  # Table 1: stages 0-3
BATCH_EPISODES = 512  # Sec. 3.4: N_batch, finished episodes per EMA update
ADVANCE_THRESHOLD = 0.6  # Sec. 3.4: advance when r_bar > 0.6
RETREAT_THRESHOLD = 0.3  # Sec. 3.4: retreat when r_bar < 0.3
WARMUP_BATCHES = 5  # Sec. 3.4: "a 5-batch warm-up suppresses EMA updates"
BETA_UP = 0.02  # Sec. 3.4: beta when r_t > r_bar_t (slow rise)
BETA_DOWN = 0.10  # Sec. 3.4: beta when r_t <= r_bar_t (fast fall)
# Sec. 3.4: which batches with r_bar < 0.3 retreat (``may_retreat``) and where the EMA starts after
# a retreat: "literal", every one (the paper's rule as written; the default), or the options
# "falling" and "restart".
# Implementation detail: "falling" retreats only on a batch whose success rate r is below the
# r_bar it meets (the EMA falls, beta = 0.10). r_bar is not reset at a transition, so a retreat
# leaves it under 0.3; under 0.28 / 0.98 = 0.2857 the literal rule retreats again on the first
# batch after the warm-up even at 100 % success, where the paper gives "a fast EMA decline" as
# a retreat's reason.
# Implementation detail: "restart" is "falling" (a batch that raises or holds r_bar never
# demotes) plus, after a retreat only, r_bar := r on the first batch after the warm-up instead
# of the EMA update, so that advancing again rests on the lower stage's own batches. Left just
# under 0.3, r_bar climbs to 0.6 at beta = 0.02 in 28-29 batches even at 100 % success, a stint
# in a stage the team masters that the paper's "stage retreat is rapid" does not call for.
# The guard is kept because the restart's batch would otherwise retreat again wherever r < 0.3
# (r_bar := r), however far it rose from the r_bar it met. After an advance r_bar is carried
# over as under the literal rule: it guards a harder stage's first poor batches from an
# immediate retreat.
RETREAT_RULES = ("literal", "falling", "restart")
ADV_TARGET = 0.30  # Sec. 3.5: T_adv, target adversary win rate
ADV_BAND = 0.10  # Sec. 3.5: delta, tolerance band around T_adv
SIGMA_ETA = 0.05  # Sec. 3.5: eta, fractional step of the sigma update
# Implementation detail (an option, ``TrainConfig.authority_rule``): Sec. 3.5's rule moving the
# adversarial wind's authority level in [0, 1] instead of sigma, by this much a batch (20
# batches from the kit's default wind model to the run's full authority).
AUTHORITY_STEP = 0.05
# Implementation detail: the bounds box must contain every spawn point with this much room,
# so that no episode starts (nearly) out of bounds (DESIGN 4).
BOUNDS_MARGIN_M = 0.3


@dataclass(frozen=True)
class Stage:
    """One row of Table 1, plus the choices the paper leaves open (marked below)."""

    index: int  # Table 1: stage number 0-3
    sigma: float  # Table 1: Dryden turbulence std (m/s); 4 and 7 mirror sea states 4 and 5
    ocean: bool  # Table 1: ocean effects (deck motion) on, only in stage 3
    spawn: str  # Table 1: "tight" or "normal"
    # Table 1 caption ("tight 0.3-0.8 m, normal 0-1.7 m"), read per DESIGN 4 as the
    # drone's spawn distance from the goal (min, max) in m.
    spawn_radius_m: tuple
    # Implementation detail: Table 1 names the bounds "tight"/"normal" without sizes; this is
    # the half-side (m) of the cube around the goal the drone must stay in, chosen to hold
    # every spawn point plus BOUNDS_MARGIN_M.
    bounds_half_m: float
    arm_frozen: bool  # Sec. 3.4: stage 0 freezes the arm upright, the drone pre-trains alone
    adversary: bool  # Sec. 3.4: "adversarial pressure is rolled out starting from stage 2"
    # Implementation detail: Sec. 3.5 names stage-specific [sigma_min, sigma_max] but gives
    # no values; we use [0.5 sigma, sigma] in stages 2-3 (Table 1's sigma is the cap) and
    # (0, 0) where there is no wind. The paper's HARL-AC settles at 90.8 % training success,
    # an adversary win rate under the band's 20 %, where the rule would raise sigma if it
    # could: so sigma sat at its cap, and the cap is the sea state the stage stands for.
    sigma_min: float
    sigma_max: float

    def __post_init__(self):
        if self.spawn not in ("tight", "normal"):
            raise ValueError(f"Stage {self.index}: spawn must be 'tight' or 'normal', got {self.spawn!r}.")
        r_min, r_max = self.spawn_radius_m
        if not 0.0 <= r_min <= r_max:
            raise ValueError(f"Stage {self.index}: spawn_radius_m must be (min, max) with 0 <= min <= max, "
                             f"got {self.spawn_radius_m}.")
        if not self.bounds_half_m > r_max + BOUNDS_MARGIN_M:
            raise ValueError(f"Stage {self.index}: bounds_half_m={self.bounds_half_m} m must exceed the largest "
                             f"spawn distance {r_max} m by more than {BOUNDS_MARGIN_M} m, or episodes would "
                             "start out of bounds; enlarge the bounds or shrink the spawn range.")
        if not self.sigma_min <= self.sigma <= self.sigma_max:
            raise ValueError(f"Stage {self.index}: need sigma_min <= sigma <= sigma_max, got "
                             f"{self.sigma_min} <= {self.sigma} <= {self.sigma_max}.")


STAGES = (  # Table 1 as data
    #     index sigma ocean  spawn     spawn_radius_m  bounds arm_frozen adversary sigma_min sigma_max
    Stage(0,    0.0,  False, "tight",  (0.3, 0.8),     1.3,   True,      False,    0.0,      0.0),
    Stage(1,    0.0,  False, "normal", (0.0, 1.7),     2.5,   False,     False,    0.0,      0.0),
    Stage(2,    4.0,  False, "normal", (0.0, 1.7),     2.5,   False,     True,     2.0,      4.0),
    Stage(3,    7.0,  True,  "normal", (0.0, 1.7),     2.5,   False,     True,     3.5,      7.0),
)


def get_stage(stage):
    """Table 1: the row of stage ``stage`` (an int 0-3); raises ValueError for anything else."""
    if isinstance(stage, bool) or not isinstance(stage, (int, np.integer)) or not 0 <= stage < NUM_STAGES:
        raise ValueError(f"stage must be an int in 0..{NUM_STAGES - 1} (Table 1), got {stage!r}.")
    return STAGES[int(stage)]


def ema_update(r_bar, r):
    """Sec. 3.4, Stage progression: asymmetric EMA of the batch success rate.

    r_bar' = (1 - beta) r_bar + beta r, beta = 0.02 if r > r_bar else 0.10 (also when r == r_bar).
    """
    beta = BETA_UP if r > r_bar else BETA_DOWN
    return (1.0 - beta) * r_bar + beta * r


def stage_step(stage, r_bar, advance=ADVANCE_THRESHOLD, retreat=RETREAT_THRESHOLD, can_retreat=True):
    """Sec. 3.4, Stage progression: advance when r_bar > 0.6, retreat when r_bar < 0.3, within 0-3;
    no retreat where ``can_retreat`` is false (``may_retreat``)."""
    if r_bar > advance and stage < NUM_STAGES - 1:
        return stage + 1
    if can_retreat and r_bar < retreat and stage > 0:
        return stage - 1
    return stage


def may_retreat(r, r_bar, rule="literal"):
    """Sec. 3.4, "stage retreat is rapid, reflected by a fast EMA decline": may a batch of success
    rate r, meeting the EMA at r_bar (before its update), retreat? "literal": yes, whenever the
    updated r_bar is below 0.3. "falling" and "restart" (``RETREAT_RULES``): only if r < r_bar, the
    batch that lowers r_bar (beta = 0.10, or r_bar := r under "restart"); one with r >= r_bar raises
    or holds it and never retreats.

    "literal" and "falling" differ only on a batch that meets r_bar already below 0.3 at a stage above 0: the
    first after a retreat's warm-up (r_bar is not reset), or a fresh curriculum's above stage 0.
    Anywhere else a retreat needs r_bar to cross 0.3 downwards, which only a falling batch does.
    """
    return check_retreat_rule(rule) == "literal" or r < r_bar


def check_retreat_rule(rule):
    """``rule`` if it is one of ``RETREAT_RULES``; a ValueError naming them otherwise."""
    if rule not in RETREAT_RULES:
        raise ValueError(f"retreat_rule must be one of {', '.join(RETREAT_RULES)}, got {rule!r}.")
    return rule


def sigma_update(sigma, adv_win_rate, sigma_min, sigma_max, target=ADV_TARGET, band=ADV_BAND, eta=SIGMA_ETA):
    """Sec. 3.5, Bidirectional adversarial curriculum: multiplicative sigma update.

    sigma grows by (1 + eta) when the adversary wins too rarely (R_adv < T_adv - delta), shrinks
    by (1 - eta) when it wins too often (R_adv > T_adv + delta), and stays otherwise. The paper
    says sigma is "strictly clamped" to [sigma_min, sigma_max], so the result is clamped in
    every branch, including the unchanged one (a sigma handed in outside the bounds).
    """
    if sigma_min > sigma_max:
        raise ValueError(f"sigma_min={sigma_min} must not exceed sigma_max={sigma_max}; check the stage table.")
    move = band_move(adv_win_rate, target, band)
    if move:
        sigma = sigma * (1.0 + eta) if move > 0 else sigma * (1.0 - eta)
    return float(min(max(sigma, sigma_min), sigma_max))


def band_move(adv_win_rate, target=ADV_TARGET, band=ADV_BAND):
    """Sec. 3.5: which way the bidirectional rule moves the adversary's strength: +1 when it wins
    too rarely (R_adv < T_adv - delta), -1 when too often (R_adv > T_adv + delta), 0 in the band."""
    return 1 if adv_win_rate < target - band else -1 if adv_win_rate > target + band else 0


def authority_update(level, adv_win_rate, step=AUTHORITY_STEP):
    """Sec. 3.5's rule on the adversarial wind's authority instead of sigma (the kit's option,
    ``TrainConfig.authority_rule``): the level in [0, 1] (0 the kit's default wind model, 1 the
    run's full authority, ``config.wind_constants``) rises by ``step`` when the adversary wins
    too rarely, falls by it when it wins too often, and is clamped to [0, 1]."""
    return float(min(max(level + step * band_move(adv_win_rate), 0.0), 1.0))


class StageCurriculum:
    """Sec. 3.4: holds the stage, the EMA r_bar, the warm-up counter and the episode buffer.

    Feed it the outcomes of finished episodes with ``record``. Episodes are buffered until
    ``batch_episodes`` have arrived; each full batch, in order, gives one success rate r.
    During a warm-up batch the EMA is not updated and no transition is checked; otherwise
    r_bar = ema_update(r_bar, r) and then stage_step decides, retreating only where
    ``may_retreat`` allows it under ``retreat_rule``. After a transition the warm-up
    restarts and the still-buffered episodes are dropped: they were played in the old stage.
    Under "restart" a retreat also sets ``restart_pending``: the first batch after its warm-up
    sets r_bar := r instead of the EMA update (an advance leaves r_bar to the EMA).

    r_bar is not reset at a transition: the paper does not say to, and this is its literal
    reading (so a policy that keeps r > r_bar can advance again right after a warm-up); only
    "restart" sets it anew, once, after a retreat's warm-up.
    A curriculum built with start_stage > 0 also starts from r_bar = 0, so without a loaded
    checkpoint its first EMA update retreats (under the literal rule); use load_state_dict to
    resume. ``retreat_rule``: one of ``RETREAT_RULES``, "literal" (the paper's) by default.
    """

    def __init__(self, start_stage=0, batch_episodes=BATCH_EPISODES, advance=ADVANCE_THRESHOLD,
                 retreat=RETREAT_THRESHOLD, warmup_batches=WARMUP_BATCHES, retreat_rule="literal"):
        get_stage(start_stage)
        check_retreat_rule(retreat_rule)
        if batch_episodes < 1 or warmup_batches < 0:
            raise ValueError(f"need batch_episodes >= 1 and warmup_batches >= 0, got {batch_episodes} and "
                             f"{warmup_batches}.")
        if not 0.0 <= retreat < advance <= 1.0:
            raise ValueError(f"need 0 <= retreat < advance <= 1, got retreat={retreat}, advance={advance}.")
        self.batch_episodes = int(batch_episodes)
        self.advance = float(advance)
        self.retreat = float(retreat)
        self.warmup_batches = int(warmup_batches)
        self.retreat_rule = retreat_rule
        self.stage = int(start_stage)
        self.r_bar = 0.0
        self.batch_index = 0  # completed batches
        self.warmup_left = 0
        self.restart_pending = False  # "restart": the next EMA-updated batch sets r_bar := r
        self.transitions = []  # dicts: batch, env_step, from_stage, to_stage, r_bar
        self.history = []  # one dict per batch: batch, env_step, stage, success_rate, r_bar, warmup
        self.pending = np.zeros(0, dtype=bool)  # finished episodes not yet in a batch

    def record(self, successes, env_step):
        """Buffer the outcomes of finished episodes; process every full batch; return the transitions.

        successes: 1-D bool array, one entry per episode that finished (any length, may be empty).
        env_step: the global environment step, stored in the logs. In ``history``, ``stage`` is
        the stage the batch was played in and ``batch`` counts batches from 1.
        """
        successes = np.asarray(successes)
        if successes.ndim != 1 or not (successes.dtype == bool or np.isin(successes, (0, 1)).all()):
            raise ValueError("successes must be a 1-D array of booleans (one per finished episode), got "
                             f"shape {successes.shape} and dtype {successes.dtype}.")
        self.pending = np.concatenate([self.pending, successes.astype(bool)])
        changes = []
        while self.pending.size >= self.batch_episodes:
            batch, self.pending = self.pending[:self.batch_episodes], self.pending[self.batch_episodes:]
            change = self._process_batch(float(batch.mean()), int(env_step))
            if change is not None:
                changes.append(change)
                self.pending = self.pending[:0]
        return changes

    def _process_batch(self, r, env_step):
        self.batch_index += 1
        warmup = self.warmup_left > 0
        can_retreat = may_retreat(r, self.r_bar, self.retreat_rule)  # against r_bar before the update
        if warmup:
            self.warmup_left -= 1
        elif self.restart_pending:
            self.r_bar, self.restart_pending = r, False
        else:
            self.r_bar = ema_update(self.r_bar, r)
        self.history.append(dict(batch=self.batch_index, env_step=env_step, stage=self.stage,
                                 success_rate=r, r_bar=self.r_bar, warmup=warmup))
        if warmup:
            return None
        new_stage = stage_step(self.stage, self.r_bar, self.advance, self.retreat, can_retreat)
        if new_stage == self.stage:
            return None
        change = dict(batch=self.batch_index, env_step=env_step, from_stage=self.stage,
                      to_stage=new_stage, r_bar=self.r_bar)
        self.transitions.append(change)
        self.stage = new_stage
        self.warmup_left = self.warmup_batches
        self.restart_pending = self.retreat_rule == "restart" and new_stage < change["from_stage"]
        return change

    def _config(self):
        return dict(batch_episodes=self.batch_episodes, advance=self.advance, retreat=self.retreat,
                    warmup_batches=self.warmup_batches, retreat_rule=self.retreat_rule)

    def state_dict(self):
        """A plain, JSON-serialisable dict of the whole state (buffered episodes included)."""
        return dict(config=self._config(), stage=self.stage, r_bar=self.r_bar, batch_index=self.batch_index,
                    warmup_left=self.warmup_left, restart_pending=self.restart_pending,
                    transitions=[dict(t) for t in self.transitions],
                    history=[dict(h) for h in self.history], pending=self.pending.tolist())

    def load_state_dict(self, d):
        """Restore a state saved by state_dict; raises ValueError if it came from another config.
        A state saved before ``retreat_rule`` existed was the literal rule's, and one saved before
        ``restart_pending`` existed had no restart pending."""
        saved = {"retreat_rule": "literal", **d["config"]}
        if saved != self._config():
            raise ValueError(f"This checkpoint's curriculum config {saved} differs from this run's "
                             f"{self._config()}; build the StageCurriculum with the checkpoint's settings.")
        self.stage = int(get_stage(d["stage"]).index)
        self.r_bar = float(d["r_bar"])
        self.batch_index = int(d["batch_index"])
        self.warmup_left = int(d["warmup_left"])
        self.restart_pending = bool(d.get("restart_pending", False))
        self.transitions = [dict(t) for t in d["transitions"]]
        self.history = [dict(h) for h in d["history"]]
        self.pending = np.array(d["pending"], dtype=bool)
