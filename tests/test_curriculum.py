"""Tests of curriculum.py: Table 1, Sec. 3.4 (stage progression) and Sec. 3.5 (bidirectional sigma).

The stage curriculum is checked against hand-computed transition batches and against a plain
oracle loop written from the paper's rule, on scripted and on random success-rate sequences;
the options of retreating only on a falling EMA (``retreat_rule="falling"``) and of restarting the
EMA after a retreat's warm-up (``"restart"``) against the literal rule: where they part, and where
they must not.
"""

import json

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

import curriculum as cur

TO_STAGE_3 = [1.0] * 46 + [0.0] * 5 + [1.0] + [0.0] * 5 + [1.0] + [0.0] * 5  # stage 3 at batch 58, r_bar 0.6208
# successes of 8 a batch: to stage 3 as TO_STAGE_3, six failing batches, 1 of 8, a retreat at r_bar 0.2785 < 0.2857,
# then the warm-up and 100 % batches
CASCADE = [8] * 46 + [0] * 5 + [8] + [0] * 5 + [8] + [0] * 5 + [0] * 6 + [1, 0] + [8] * 40


def batch(rate, n=cur.BATCH_EPISODES, seed=0):
    """n episode outcomes with exactly round(rate * n) successes, in shuffled order."""
    out = np.arange(n) < round(rate * n)
    np.random.default_rng(seed).shuffle(out)
    return out


def oracle(rates, warmup_batches=cur.WARMUP_BATCHES, advance=0.6, retreat=0.3, stage=0, rule="literal"):
    """Sec. 3.4 restated as a plain loop: per batch (stage played, r_bar after, warm-up?) and the transitions.
    Under ``rule`` "falling" or "restart" a batch retreats only if its rate is below the r_bar it met; under
    "restart" the first batch after a retreat's warm-up sets r_bar to its rate."""
    r_bar, warm, rows, transitions, restart = 0.0, 0, [], [], False
    for b, r in enumerate(rates, start=1):
        in_warmup, fell = warm > 0, r < r_bar
        if in_warmup:
            warm -= 1
        elif restart:
            r_bar, restart = r, False
        else:
            beta = 0.02 if r > r_bar else 0.10
            r_bar = (1 - beta) * r_bar + beta * r
        rows.append((stage, r_bar, in_warmup))
        retreats = r_bar < retreat and stage > 0 and (rule == "literal" or fell)
        if not in_warmup and (r_bar > advance and stage < 3 or retreats):
            new = stage + 1 if r_bar > advance and stage < 3 else stage - 1
            transitions.append((b, stage, new))
            stage, warm, restart = new, warmup_batches, rule == "restart" and new < stage
    return rows, transitions


def test_constants_match_the_paper():
    """Sec. 3.4-3.5: N_batch 512, thresholds 0.6/0.3, 5 warm-up batches, beta 0.02/0.10,
    T_adv 0.30, delta 0.10, eta 0.05."""
    assert (cur.BATCH_EPISODES, cur.ADVANCE_THRESHOLD, cur.RETREAT_THRESHOLD, cur.WARMUP_BATCHES) == (512, 0.6, 0.3, 5)
    assert (cur.BETA_UP, cur.BETA_DOWN, cur.ADV_TARGET, cur.ADV_BAND, cur.SIGMA_ETA) == (0.02, 0.10, 0.30, 0.10, 0.05)


def test_stage_table_is_table_1():
    """Table 1, Sec. 3.4 and DESIGN 4/7: sigma 0/0/4/7, ocean only in 3, tight spawn only in 0,
    arm frozen only in 0, adversary from stage 2, sigma bounds 0.5x/1x, bounds hold every spawn."""
    assert cur.NUM_STAGES == len(cur.STAGES) == 4
    assert [s.index for s in cur.STAGES] == [0, 1, 2, 3]
    assert [s.sigma for s in cur.STAGES] == [0, 0, 4, 7]
    assert [s.ocean for s in cur.STAGES] == [False, False, False, True]
    assert [s.spawn for s in cur.STAGES] == ["tight", "normal", "normal", "normal"]
    assert [s.spawn_radius_m for s in cur.STAGES] == [(0.3, 0.8)] + [(0.0, 1.7)] * 3
    assert [s.bounds_half_m for s in cur.STAGES] == [1.3, 2.5, 2.5, 2.5]
    assert [s.arm_frozen for s in cur.STAGES] == [True, False, False, False]
    assert [s.adversary for s in cur.STAGES] == [False, False, True, True]
    assert [(s.sigma_min, s.sigma_max) for s in cur.STAGES] == [(0, 0), (0, 0), (2, 4), (3.5, 7)]
    for s in cur.STAGES:
        assert s.bounds_half_m > s.spawn_radius_m[1] + 0.3


def test_stage_rejects_bounds_that_do_not_hold_the_spawn():
    """DESIGN 4: an episode that starts out of bounds is a bug, so such a row cannot be built."""
    row = cur.STAGES[1]
    with pytest.raises(ValueError, match="bounds_half_m"):
        cur.Stage(**{**row.__dict__, "bounds_half_m": 1.9})
    with pytest.raises(ValueError, match="sigma_min <= sigma"):
        cur.Stage(**{**row.__dict__, "sigma": 1.0})
    with pytest.raises(ValueError, match="stage must be an int"):
        cur.get_stage(4)


@given(st.floats(0, 1), st.floats(0, 1))
@example(0.8132702392002724, 0.8132702392002724)  # here 0.98 x + 0.02 x != x in floating point
@example(0.5, 0.5)
def test_ema_update_is_asymmetric(r_bar, r):
    """Sec. 3.4: beta = 0.02 when r > r_bar (slow rise), 0.10 when r <= r_bar (fast fall), r == r_bar too."""
    beta = 0.02 if r > r_bar else 0.10
    assert min(r_bar, r) - 1e-15 <= cur.ema_update(r_bar, r) <= max(r_bar, r) + 1e-15
    assert cur.ema_update(r_bar, r) == (1 - beta) * r_bar + beta * r


@given(st.integers(0, 3), st.floats(0.0, 1.0))
@example(1, 0.6)  # on the advance threshold: stay
@example(1, 0.3)  # on the retreat threshold: stay
def test_stage_step_advances_above_0_6_and_retreats_below_0_3(stage, r_bar):
    """Sec. 3.4: advance when r_bar > 0.6, retreat when r_bar < 0.3, never beyond stages 0-3."""
    new = cur.stage_step(stage, r_bar)
    want = stage + 1 if r_bar > 0.6 else stage - 1 if r_bar < 0.3 else stage
    assert new == min(max(want, 0), 3)


def test_ema_update_by_hand():
    """Sec. 3.4: from 0.5, a batch at 1.0 rises by 0.02 * 0.5, a batch at 0.0 falls by 0.10 * 0.5."""
    assert cur.ema_update(0.5, 1.0) == pytest.approx(0.51, abs=1e-15)
    assert cur.ema_update(0.5, 0.0) == pytest.approx(0.45, abs=1e-15)


def test_scripted_sequence_advances_retreats_and_warms_up():
    """Sec. 3.4: the stage after each batch, the transition batches and the 5 silent warm-up batches.

    By hand: from r_bar = 0 with r = 1, r_bar_k = 1 - 0.98^k first exceeds 0.6 at
    k = ceil(ln 0.4 / ln 0.98) = 46. r_bar is not reset, so batches 47-51 (r = 0, ignored) leave it
    at 0.6052 and one r = 1 batch after each warm-up advances again: batch 52 (1 -> 2) and
    58 (2 -> 3). Stage 3 cannot advance: six r = 1 batches (64-69) lift r_bar to
    1 - (1 - 0.6208) 0.98^6 = 0.664; then r = 0 multiplies it by 0.9 per batch, and
    0.664 * 0.9^8 = 0.286 < 0.3 retreats at batch 77 (3 -> 2). r_bar is then already below 0.3,
    so the first batch after each warm-up retreats again: 83 (2 -> 1) and 89 (1 -> 0).
    """
    rates = [1.0] * 46 + [0.0] * 5 + [1.0] + [0.0] * 5 + [1.0] + [0.0] * 5 + [1.0] * 6 + [0.0] * 30
    c = cur.StageCurriculum()
    stages_after = []
    for b, r in enumerate(rates):
        c.record(batch(r, seed=b), env_step=1000 * (b + 1))
        stages_after.append(c.stage)
    expected = [(46, 0, 1), (52, 1, 2), (58, 2, 3), (77, 3, 2), (83, 2, 1), (89, 1, 0)]  # by hand, above
    assert [(t["batch"], t["from_stage"], t["to_stage"]) for t in c.transitions] == expected
    rows, _ = oracle(rates)
    assert c.stage == 0 and stages_after[45] == 1 and stages_after[44] == 0 and max(stages_after) == 3
    assert [h["r_bar"] for h in c.history] == [r_bar for _, r_bar, _ in rows]
    assert [h["stage"] for h in c.history] == [s for s, _, _ in rows]
    warm = [h["batch"] for h in c.history if h["warmup"]]
    assert warm == [b for t, _, _ in expected for b in range(t + 1, t + 6)]
    for h in c.history:  # no EMA update during warm-up
        if h["warmup"]:
            assert h["r_bar"] == c.history[h["batch"] - 2]["r_bar"]
    assert c.transitions[0]["env_step"] == 46_000 and c.transitions[0]["r_bar"] == pytest.approx(1 - 0.98 ** 46)


def test_leftover_episodes_stay_buffered_in_order():
    """Sec. 3.4: the EMA is updated per batch of 512 finished episodes; the rest waits for the next batch."""
    c = cur.StageCurriculum()
    assert c.record(np.ones(300, bool), 1) == [] and c.batch_index == 0 and c.pending.size == 300
    c.record(np.zeros(300, bool), 2)
    assert c.batch_index == 1 and c.pending.size == 88
    assert c.history[0]["success_rate"] == 300 / 512
    c.record(np.array([], bool), 3)
    c.record(np.ones(424 + 1024 + 7, bool), 4)
    assert c.batch_index == 4 and c.pending.size == 7
    assert [h["success_rate"] for h in c.history[1:]] == [424 / 512, 1.0, 1.0]


def test_leftovers_from_the_old_stage_are_dropped_at_a_transition():
    """Sec. 3.4 + implementation detail: episodes buffered when the stage changes were played in the old stage."""
    moving = cur.StageCurriculum(advance=0.01, retreat=0.0)
    changes = moving.record(np.ones(512 + 100, bool), 7)
    assert changes == [dict(batch=1, env_step=7, from_stage=0, to_stage=1, r_bar=0.02)]
    assert moving.pending.size == 0 and moving.warmup_left == 5
    staying = cur.StageCurriculum(advance=0.5)
    assert staying.record(np.ones(512 + 100, bool), 7) == [] and staying.pending.size == 100


@given(st.lists(st.integers(0, 8), max_size=120), st.integers(0, 3), st.integers(0, 3),
       st.sampled_from(cur.RETREAT_RULES))
@example(CASCADE, 5, 0, "restart")
def test_random_sequences_match_the_oracle_and_stay_in_range(successes_per_batch, warmup, start, rule):
    """Sec. 3.4: any sequence of success rates moves one stage at a time, within 0-3, exactly as the rule says
    (the literal retreat, the falling one and the restart)."""
    c = cur.StageCurriculum(start_stage=start, batch_episodes=8, warmup_batches=warmup, retreat_rule=rule)
    for b, k in enumerate(successes_per_batch):
        c.record(batch(k / 8, n=8, seed=b), b)
        assert 0 <= c.stage <= 3
    assert all(abs(t["to_stage"] - t["from_stage"]) == 1 for t in c.transitions)
    rows, expected = oracle([k / 8 for k in successes_per_batch], warmup_batches=warmup, stage=start, rule=rule)
    assert [(t["batch"], t["from_stage"], t["to_stage"]) for t in c.transitions] == expected
    assert [h["r_bar"] for h in c.history] == [r_bar for _, r_bar, _ in rows]


@given(st.lists(st.booleans(), max_size=60), st.lists(st.integers(0, 60), max_size=8))
def test_any_split_into_record_calls_gives_the_same_batches(episodes, cuts):
    """Sec. 3.4: batches are counted in finished episodes, so how the episodes arrive does not matter
    (thresholds set so no transition, which would drop leftovers, can happen)."""
    episodes = np.array(episodes, bool)
    whole = cur.StageCurriculum(batch_episodes=4, advance=1.0, retreat=0.0)
    whole.record(episodes, 0)
    split = cur.StageCurriculum(batch_episodes=4, advance=1.0, retreat=0.0)
    for part in np.split(episodes, sorted(cuts)):
        split.record(part, 0)
    assert split.state_dict() == whole.state_dict()
    assert whole.batch_index == len(episodes) // 4


def test_state_dict_round_trip_continues_identically():
    """Checkpoint resume (STYLE 6): a JSON round trip of state_dict, leftovers included, continues as if
    uninterrupted; a checkpoint from another config is refused."""
    rng = np.random.default_rng(5)
    a = cur.StageCurriculum()
    for b in range(60):
        a.record(rng.random(512 + 37 * (b % 3)) < 0.9, b)
    saved = json.loads(json.dumps(a.state_dict()))
    b_ = cur.StageCurriculum()
    b_.load_state_dict(saved)
    assert b_.state_dict() == a.state_dict() and a.pending.size > 0 and a.transitions
    for step in range(40):
        chunk = rng.random(400) < 0.2
        assert a.record(chunk, step) == b_.record(chunk, step)
    assert b_.state_dict() == a.state_dict()
    with pytest.raises(ValueError, match="differs from this run"):
        cur.StageCurriculum(warmup_batches=3).load_state_dict(saved)


# ----------------------------------------------------------------- the retreat rule


def play(rates, rule, n=8, **kw):
    """A StageCurriculum of batches of ``n`` episodes under retreat rule ``rule``, fed ``rates`` one batch at a time."""
    c = cur.StageCurriculum(batch_episodes=n, retreat_rule=rule, **kw)
    for b, r in enumerate(rates):
        c.record(batch(r, n=n, seed=b), b)
    return c


def met(c, h):
    """The r_bar that history entry ``h`` of curriculum ``c`` met: the one before its update."""
    return c.history[h["batch"] - 2]["r_bar"] if h["batch"] > 1 else 0.0


def eighths(successes):
    return [k / 8 for k in successes]


@given(st.floats(0, 1), st.floats(0, 1), st.integers(0, 3))
@example(0.5, 0.5, 2)  # r == r_bar holds r_bar: no retreat under the falling rule
def test_may_retreat_always_under_the_literal_rule_and_on_a_fall_only_under_the_options(r, r_bar, stage):
    """Sec. 3.4's retreat, and the options: the falling rule and the restart let a batch retreat only if
    r < r_bar; a stage step that may not retreat still advances."""
    assert cur.may_retreat(r, r_bar, "literal")
    assert cur.may_retreat(r, r_bar, "falling") == cur.may_retreat(r, r_bar, "restart") == (r < r_bar)
    assert cur.stage_step(stage, r_bar, can_retreat=False) == (min(stage + 1, 3) if r_bar > 0.6 else stage)
    with pytest.raises(ValueError, match="retreat_rule must be one of literal, falling, restart"):
        cur.may_retreat(r, r_bar, "never")


def test_a_perfect_batch_after_a_retreat_demotes_only_under_the_literal_rule():
    """Sec. 3.4, "stage retreat is rapid, reflected by a fast EMA decline": the cascade the literal rule allows.

    By hand: TO_STAGE_3 reaches stage 3 at batch 58 with r_bar 0.6208; six r = 0 batches (64-69) take it to
    0.6208 x 0.9^6 = 0.3299, r = 0.15 to 0.3120, r = 0 to 0.2808 < 0.3: both rules retreat at batch 71 (3 -> 2).
    0.2808 < 0.28 / 0.98, so after the warm-up (72-76) a batch at 100 % lifts r_bar only to 0.2952, still under
    0.3: the literal rule retreats again (77, 2 -> 1) on a batch that could not be bettered; the falling one stays
    in stage 2 and, r = 1 throughout, advances at 106 (2 -> 3), where the literal one is back in stage 3 at 117.
    """
    rates = TO_STAGE_3 + [0.0] * 6 + [0.15, 0.0] + [1.0] * 50
    literal, falling = (play(rates, rule, n=512) for rule in ("literal", "falling"))
    moves = {c.retreat_rule: [(t["batch"], t["from_stage"], t["to_stage"]) for t in c.transitions]
             for c in (literal, falling)}
    common = [(46, 0, 1), (52, 1, 2), (58, 2, 3), (71, 3, 2)]
    assert moves == {"literal": common + [(77, 2, 1), (111, 1, 2), (117, 2, 3)], "falling": common + [(106, 2, 3)]}
    assert literal.transitions[3]["r_bar"] == pytest.approx(0.2808, abs=1e-4) and 0.2808 < 0.28 / 0.98
    assert literal.transitions[4]["r_bar"] == pytest.approx(0.2952, abs=1e-4)
    assert literal.history[:77] == falling.history[:77]  # the same EMA up to the batch decided apart


@given(st.lists(st.integers(0, 8), max_size=150), st.integers(0, 3), st.integers(0, 3))
@example(CASCADE, 5, 0)
@example([0], 5, 2)  # a fresh curriculum above stage 0 meets r_bar = 0, and r = 0 holds it
def test_the_falling_rule_never_retreats_on_a_batch_that_rises_or_holds(successes, warmup, start):
    """The option: a retreat only on a batch whose rate r is below the r_bar it met; r >= r_bar never retreats."""
    c = play(eighths(successes), "falling", warmup_batches=warmup, start_stage=start)
    retreats = [c.history[t["batch"] - 1] for t in c.transitions if t["to_stage"] < t["from_stage"]]
    assert all(h["success_rate"] < met(c, h) for h in retreats)


@given(st.lists(st.integers(0, 8), max_size=150), st.integers(0, 3), st.integers(0, 3))
@example(CASCADE, 5, 0)
@example([8], 5, 2)  # a fresh curriculum above stage 0
def test_the_rules_part_only_on_a_batch_that_meets_r_bar_already_below_0_3(successes, warmup, start):
    """What the option changes, exactly. Both rules keep the same history and transitions up to the first
    transition one has and the other has not: a literal retreat on a batch that rose or held (r >= the r_bar it
    met), which met r_bar < 0.3 at a stage above 0, as a fresh curriculum's first batch or the first after a
    retreat's warm-up (anywhere else r_bar < 0.3 would have retreated a batch earlier). r_bar is the same EMA
    under both rules up to there."""
    literal, falling = (play(eighths(successes), rule, warmup_batches=warmup, start_stage=start)
                        for rule in ("literal", "falling"))
    pairs = list(zip(literal.transitions + [None], falling.transitions + [None]))
    j = next((k for k, (a, b) in enumerate(pairs) if a != b), None)
    if j is None:
        assert literal.history == falling.history
        return
    a, b = pairs[j]
    assert a is not None and a["to_stage"] == a["from_stage"] - 1 and (b is None or b["batch"] > a["batch"])
    h = literal.history[a["batch"] - 1]
    assert literal.history[:a["batch"]] == falling.history[:a["batch"]]
    assert h["stage"] > 0 and h["success_rate"] >= met(literal, h) and met(literal, h) < 0.3
    before = literal.transitions[:j]
    assert (not before and a["batch"] == 1) or (before[-1]["to_stage"] < before[-1]["from_stage"]
                                                and a["batch"] == before[-1]["batch"] + warmup + 1)


@given(st.lists(st.integers(0, 4), max_size=80), st.integers(0, 5))
@example([0] * 40, 5)  # stage 3 -> 2 -> 1 -> 0, one retreat after each warm-up
def test_on_a_declining_sequence_both_rules_retreat_alike(successes, warmup):
    """From stage 3 (r = 1 until the third advance and its warm-up; r_bar > 0.6), a non-increasing sequence of
    rates at most 0.5: every batch falls below the r_bar it meets, so the option retreats where the literal rule
    does."""
    rise = [1.0] * (46 + 2 * (warmup + 1) + warmup)
    literal, falling = (play(rise + sorted(eighths(successes), reverse=True), rule, warmup_batches=warmup)
                        for rule in ("literal", "falling"))
    assert [t["to_stage"] for t in literal.transitions[:3]] == [1, 2, 3] and literal.transitions[2]["batch"] + warmup \
        == len(rise) and literal.history[len(rise) - 1]["r_bar"] > 0.6
    assert all(h["success_rate"] < met(literal, h) for h in literal.history[len(rise):])  # the premise: falls only
    assert literal.transitions == falling.transitions and literal.history == falling.history
    if successes == [0] * 40:
        assert [t["to_stage"] for t in falling.transitions] == [1, 2, 3, 2, 1, 0]


@given(st.lists(st.integers(0, 8), max_size=200), st.integers(0, 5))
@example([8] * 100, 5)  # stage 0 -> 1 -> 2 -> 3
def test_on_a_rising_sequence_the_rules_advance_alike_and_never_retreat(successes, warmup):
    """From a fresh curriculum, a non-decreasing sequence of rates never lowers r_bar, so no rule retreats
    and the options advance exactly where the literal rule does: nothing differs."""
    literal, falling, restart = (play(sorted(eighths(successes)), rule, warmup_batches=warmup)
                                 for rule in cur.RETREAT_RULES)
    assert literal.transitions == falling.transitions == restart.transitions
    assert literal.history == falling.history == restart.history
    assert all(t["to_stage"] == t["from_stage"] + 1 for t in literal.transitions)
    if successes == [8] * 100:
        assert [t["batch"] for t in falling.transitions] == [46, 46 + warmup + 1, 46 + 2 * (warmup + 1)]


@given(st.lists(st.integers(0, 8), max_size=150), st.integers(0, 4), st.integers(0, 3),
       st.sampled_from(("falling", "restart")))
@example(CASCADE, 5, 0, "falling")
@example(CASCADE, 5, 0, "restart")
def test_under_the_options_every_transition_keeps_its_warm_up(successes, warmup, start, rule):
    """Sec. 3.4: after every transition, the next ``warmup`` batches leave r_bar as it was and move no stage
    (under "restart" too: its r_bar := r waits for the warm-up's end)."""
    c = play(eighths(successes), rule, warmup_batches=warmup, start_stage=start)
    for t in c.transitions:
        after = c.history[t["batch"]:t["batch"] + warmup]
        assert all(h["warmup"] and h["r_bar"] == t["r_bar"] and h["stage"] == t["to_stage"] for h in after)
        assert not [u for u in c.transitions if t["batch"] < u["batch"] <= t["batch"] + warmup]
    assert sum(h["warmup"] for h in c.history) == sum(min(warmup, c.batch_index - t["batch"]) for t in c.transitions)


# ----------------------------------------------------------------- the restart after a retreat
def retreat_then(rule, warmup, falls, tail):
    """A curriculum of batches of 8 under ``rule``: to stage 3 at 100 % (three advances, each r_bar > 0.6 carried
    over), then the rates ``falls`` (at most 0.25 each, so each is below the r_bar > 0.3 it meets), and 0 after
    them, until the first retreat (3 -> 2), then ``tail``. Returns it and that retreat."""
    c = play([1.0] * (46 + 2 * (warmup + 1) + warmup), rule, warmup_batches=warmup)
    assert c.stage == 3 and c.warmup_left == 0
    for r in falls + [0.0] * 20:
        c.record(batch(r, n=8, seed=c.batch_index), c.batch_index)
        if c.stage < 3:
            break
    retreat = c.transitions[-1]
    assert (retreat["from_stage"], retreat["to_stage"]) == (3, 2)
    for r in tail:
        c.record(batch(r, n=8, seed=c.batch_index), c.batch_index)
    return c, retreat


FALLS = st.lists(st.integers(0, 2).map(lambda k: k / 8), max_size=30)


@given(st.integers(0, 5), FALLS, st.lists(st.integers(0, 8).map(lambda k: k / 8), max_size=120))
@example(5, [], [1.0] * 5 + [0.125] + [1.0] * 6)  # the restart's batch falls (0.125 < 0.2969): 2 -> 1, then 1 -> 2
def test_the_restart_sets_r_bar_to_the_first_rate_after_each_retreats_warm_up(warmup, falls, tail):
    """"restart": the first batch after a retreat's warm-up sets r_bar to its rate exactly; every other batch
    out of a warm-up, the first after an advance's warm-up included, is the EMA update of the r_bar it met."""
    c, _ = retreat_then("restart", warmup, falls, tail)
    restarts = {t["batch"] + warmup + 1 for t in c.transitions if t["to_stage"] < t["from_stage"]}
    for h in c.history:
        if h["batch"] in restarts:
            assert not h["warmup"] and h["r_bar"] == h["success_rate"]
        elif not h["warmup"]:
            assert h["r_bar"] == cur.ema_update(met(c, h), h["success_rate"])
    if tail == [1.0] * 5 + [0.125] + [1.0] * 6:
        assert [(t["batch"], t["to_stage"], t["r_bar"]) for t in c.transitions][4:] == [(76, 1, 0.125), (82, 2, 1.0)]


@given(st.integers(0, 5), FALLS, st.integers(5, 8))
@example(5, [], 8)
def test_under_the_restart_a_team_that_masters_the_lower_stage_advances_on_the_first_batch_after_the_warm_up(
        warmup, falls, k):
    """Batches at rate k / 8 > 0.6 after a retreat: "restart" advances back on the first batch after the warm-up,
    at r_bar = k / 8; the literal and falling rules, r_bar just under 0.3 climbing at beta = 0.02, are still below."""
    tail = [k / 8] * (warmup + 1)
    restart, retreat = retreat_then("restart", warmup, falls, tail)
    back = restart.transitions[-1]
    assert (back["batch"], back["from_stage"], back["to_stage"], back["r_bar"]) == (
        retreat["batch"] + warmup + 1, 2, 3, k / 8)
    for rule in ("literal", "falling"):
        assert retreat_then(rule, warmup, falls, tail)[0].stage < 3


@given(st.integers(0, 5), FALLS, st.lists(st.integers(0, 8).map(lambda k: k / 8), max_size=60))
@example(5, [], [0.0] * 6)  # a failing batch after the advance: r_bar 1 -> 0.9, no retreat
@example(5, [], [0.0] * 20)  # r_bar 1 -> 0.2824 after 12 failing batches: a retreat, on the same batch
def test_after_an_advance_the_restart_carries_r_bar_as_the_literal_rule_does(warmup, falls, tail):
    """After an advance nothing restarts: the restart's advance back to stage 3 (at r_bar = 1) is followed by a
    warm-up at r_bar 1 and then the EMA update, exactly as a literal curriculum in stage 3 with that r_bar goes on
    (up to its next retreat, after which the restart's own rule applies); so the harder stage's first poor batches
    do not retreat at once."""
    restart, _ = retreat_then("restart", warmup, falls, [1.0] * (warmup + 1) + tail)
    back = len(restart.history) - len(tail)  # batches up to the advance back
    literal = cur.StageCurriculum(start_stage=3, batch_episodes=8, warmup_batches=warmup)
    literal.r_bar, literal.warmup_left = 1.0, warmup
    for r in tail:
        literal.record(batch(r, n=8), 0)
    end = next((t["batch"] for t in literal.transitions if t["to_stage"] < t["from_stage"]), len(tail))
    assert [h["r_bar"] for h in restart.history[back:back + end]] == [h["r_bar"] for h in literal.history[:end]]
    assert [(t["batch"] - back, t["to_stage"]) for t in restart.transitions[5:] if t["batch"] <= back + end] == [
        (t["batch"], t["to_stage"]) for t in literal.transitions if t["batch"] <= end]
    if warmup == 5 and tail == [0.0] * 6:  # the examples' warm-up: 5 batches held, then one update
        assert restart.stage == 3 and restart.r_bar == pytest.approx(0.9)
    if warmup == 5 and tail == [0.0] * 20:
        assert restart.transitions[5]["batch"] - back == 5 + 12 and restart.transitions[5]["to_stage"] == 2


@given(st.lists(st.integers(0, 8), max_size=200), st.integers(0, 8), st.integers(0, 5), st.integers(0, 3))
@example([8] * 100, 0, 5, 0)  # stage 0 -> 1 -> 2 -> 3
@example(CASCADE[:63] + [3] * 30, 0, 5, 0)  # stage 3 at batch 58, then r_bar falls to 0.3854
def test_without_a_retreat_the_three_rules_are_one(successes, floor, warmup, start):
    """On a sequence where the literal rule never retreats, the options never retreat or restart either: the same
    history and transitions under all three rules (rates at least ``floor`` / 8)."""
    rates = eighths([max(k, floor) for k in successes])
    literal, falling, restart = (play(rates, rule, warmup_batches=warmup, start_stage=start)
                                 for rule in cur.RETREAT_RULES)
    if any(t["to_stage"] < t["from_stage"] for t in literal.transitions):
        return
    assert literal.history == falling.history == restart.history
    assert literal.transitions == falling.transitions == restart.transitions


def resume(saved, rule, successes, start=100):
    """A curriculum of batches of 8 under ``rule`` loaded from ``saved`` and fed ``successes`` (of 8) a batch."""
    c = cur.StageCurriculum(batch_episodes=8, retreat_rule=rule)
    c.load_state_dict(saved)
    for k, s in enumerate(successes):
        c.record(batch(s / 8, n=8, seed=k), start + k)
    return c


@pytest.mark.parametrize("rule, pending, back", [("falling", False, 106), ("restart", True, 77)])
def test_state_dict_round_trip_keeps_the_retreat_rule(rule, pending, back):
    """Checkpoint resume under an option: a JSON round trip mid-warm-up after CASCADE's retreat at batch 71,
    leftovers included, continues as if uninterrupted, the falling rule's hold and the restart pending through
    the warm-up included (back in stage 3 at batch 106, or at 77 on the restart's r_bar := 1); a curriculum of
    the literal rule refuses the state. Without ``restart_pending`` a state has no restart pending: the
    restart curriculum then climbs as the falling one does."""
    a = play(eighths(CASCADE[:73]), rule)
    a.record(np.ones(3, bool), 73)
    saved = json.loads(json.dumps(a.state_dict()))
    assert saved["config"]["retreat_rule"] == rule and saved["restart_pending"] is pending and a.warmup_left == 3
    b = resume(saved, rule, [])
    assert b.state_dict() == a.state_dict()
    for k, successes in enumerate(CASCADE[73:]):
        chunk = batch(successes / 8, n=8, seed=k)
        assert a.record(chunk, 100 + k) == b.record(chunk, 100 + k)
    assert b.state_dict() == a.state_dict() and not b.restart_pending
    assert [t["to_stage"] for t in b.transitions] == [1, 2, 3, 2, 3] and b.transitions[-1]["batch"] == back
    with pytest.raises(ValueError, match="differs from this run"):
        cur.StageCurriculum(batch_episodes=8).load_state_dict(saved)
    del saved["restart_pending"]
    assert resume(saved, rule, CASCADE[73:]).transitions[-1]["batch"] == 106


def test_a_state_saved_before_the_retreat_rule_existed_loads_as_literal():
    """Old checkpoints have no ``retreat_rule`` in their curriculum config (nor ``restart_pending``): they were the
    literal rule's, load into a literal curriculum and go on retreating as it does (again at batch 77 of CASCADE);
    not into a falling one."""
    a = play(eighths(CASCADE[:73]), "literal")
    old = json.loads(json.dumps(a.state_dict()))
    del old["config"]["retreat_rule"], old["restart_pending"]
    b = cur.StageCurriculum(batch_episodes=8)
    b.load_state_dict(old)
    assert b.state_dict() == a.state_dict()
    for k, successes in enumerate(CASCADE[73:80]):
        b.record(batch(successes / 8, n=8, seed=k), 100 + k)
    assert [(t["batch"], t["to_stage"]) for t in b.transitions][3:] == [(71, 2), (77, 1)]
    with pytest.raises(ValueError, match="differs from this run"):
        cur.StageCurriculum(batch_episodes=8, retreat_rule="falling").load_state_dict(old)
    with pytest.raises(ValueError, match="retreat_rule must be one of literal, falling, restart"):
        cur.StageCurriculum(retreat_rule="never")


def test_record_rejects_non_boolean_outcomes():
    """STYLE 6: outcomes must be one boolean per finished episode."""
    with pytest.raises(ValueError, match="1-D array of booleans"):
        cur.StageCurriculum().record(np.full(3, 0.5), 0)
    with pytest.raises(ValueError, match="1-D array of booleans"):
        cur.StageCurriculum().record(np.ones((2, 2), bool), 0)


@given(st.floats(0.0, 1.0), st.floats(0.1, 20.0))
@example(0.2, 4.0)  # R = T - delta is not "< T - delta": unchanged
@example(0.4, 4.0)  # R = T + delta is not "> T + delta": unchanged
@example(0.0, 6.0)  # at sigma_max: growth is capped
@example(1.0, 2.0)  # at sigma_min: shrinking is floored
@example(0.1, 1.0)  # below sigma_min, growing: clamped up to sigma_min
@example(0.17, 4.0)  # just below T - delta: grows
@example(0.43, 4.0)  # just above T + delta: shrinks
def test_sigma_update_branches(r_adv, sigma):
    """Sec. 3.5: sigma x (1 + eta) if R_adv < T - delta, x (1 - eta) if R_adv > T + delta, else unchanged;
    T = 0.30, delta = 0.10, eta = 0.05; the result clamped to [sigma_min, sigma_max] = [2, 6]."""
    t_adv, delta = 0.30, 0.10
    if r_adv < t_adv - delta:
        expected = min(sigma * 1.05, 6.0)
    elif r_adv > t_adv + delta:
        expected = max(sigma * 0.95, 2.0)
    else:
        expected = sigma
    assert cur.sigma_update(sigma, r_adv, 2.0, 6.0) == min(max(expected, 2.0), 6.0)


@given(st.floats(0.0, 1.0), st.floats(0.0, 50.0), st.floats(0.0, 20.0), st.floats(0.0, 20.0))
@example(0.3, 9.0, 2.0, 6.0)  # in the band, but above sigma_max: the clamp still applies
def test_sigma_update_is_always_clamped(r_adv, sigma, lo, width):
    """Sec. 3.5: "strictly clamped within [sigma_min, sigma_max]", whatever branch is taken."""
    assert lo <= cur.sigma_update(sigma, r_adv, lo, lo + width) <= lo + width
    with pytest.raises(ValueError, match="sigma_min"):
        cur.sigma_update(sigma, r_adv, lo + width + 1.0, lo)


def test_sigma_update_tracks_the_target_win_rate():
    """Sec. 3.5: batches with the adversary winning lower sigma by 0.95 each, floored at
    sigma_min; batches with it losing raise it back by 1.05 each, capped at sigma_max."""
    s = cur.STAGES[3].sigma
    for _ in range(14):
        s = cur.sigma_update(s, 0.5, cur.STAGES[3].sigma_min, cur.STAGES[3].sigma_max)
    assert s == max(7.0 * 0.95 ** 14, 3.5) == 3.5
    for _ in range(15):
        s = cur.sigma_update(s, 0.1, cur.STAGES[3].sigma_min, cur.STAGES[3].sigma_max)
    assert s == min(3.5 * 1.05 ** 15, 7.0) == 7.0
    assert cur.sigma_update(7.0, 0.5, 3.5, 10.5) == pytest.approx(6.65)


@given(st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_the_authority_rule_moves_as_the_sigma_rule_does(level, adv_win_rate):
    """The kit's option of Sec. 3.5's rule on the wind's authority: the level moves by 0.05 the way
    sigma_update moves sigma (up while the adversary wins under 20%, down over 40%, else held),
    and stays in [0, 1]."""
    new = cur.authority_update(level, adv_win_rate)
    sigma_way = np.sign(cur.sigma_update(5.0, adv_win_rate, 0.0, 100.0) - 5.0)
    assert 0.0 <= new <= 1.0
    assert new == pytest.approx(min(max(level + cur.AUTHORITY_STEP * sigma_way, 0.0), 1.0))
    assert cur.band_move(adv_win_rate) == sigma_way
