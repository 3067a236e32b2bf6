"""Tests of curriculum.py: Table 1, Sec. 3.4 (stage progression) and Sec. 3.5 (bidirectional sigma).

The stage curriculum is checked against hand-computed transition batches and against a plain
oracle loop written from the paper's rule, on scripted and on random success-rate sequences.
"""

import json

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

import curriculum as cur


def batch(rate, n=cur.BATCH_EPISODES, seed=0):
    """n episode outcomes with exactly round(rate * n) successes, in shuffled order."""
    out = np.arange(n) < round(rate * n)
    np.random.default_rng(seed).shuffle(out)
    return out


def oracle(rates, warmup_batches=cur.WARMUP_BATCHES, advance=0.6, retreat=0.3, stage=0):
    """Sec. 3.4 restated as a plain loop: per batch (stage played, r_bar after, warm-up?) and the transitions."""
    r_bar, warm, rows, transitions = 0.0, 0, [], []
    for b, r in enumerate(rates, start=1):
        in_warmup = warm > 0
        if in_warmup:
            warm -= 1
        else:
            beta = 0.02 if r > r_bar else 0.10
            r_bar = (1 - beta) * r_bar + beta * r
        rows.append((stage, r_bar, in_warmup))
        if not in_warmup and (r_bar > advance and stage < 3 or r_bar < retreat and stage > 0):
            new = stage + 1 if r_bar > advance and stage < 3 else stage - 1
            transitions.append((b, stage, new))
            stage, warm = new, warmup_batches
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


@given(st.lists(st.integers(0, 8), max_size=120), st.integers(0, 3), st.integers(0, 3))
def test_random_sequences_match_the_oracle_and_stay_in_range(successes_per_batch, warmup, start):
    """Sec. 3.4: any sequence of success rates moves one stage at a time, within 0-3, exactly as the rule says."""
    c = cur.StageCurriculum(start_stage=start, batch_episodes=8, warmup_batches=warmup)
    for b, k in enumerate(successes_per_batch):
        c.record(batch(k / 8, n=8, seed=b), b)
        assert 0 <= c.stage <= 3
    assert all(abs(t["to_stage"] - t["from_stage"]) == 1 for t in c.transitions)
    rows, expected = oracle([k / 8 for k in successes_per_batch], warmup_batches=warmup, stage=start)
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
