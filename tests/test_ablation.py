"""The 2 x 2 ablation's analysis (``experiments.ablation``) on synthetic runs: the contrasts as
defined, an effect put in is found, a null gives p-values spread evenly, the exact p by brute force."""

import importlib
import itertools

import numpy as np
import pytest

ablation = importlib.import_module("experiments.ablation.__main__")
CELLS = list(ablation.CELLS)  # (wind, rule) pairs


def synthetic(rng, adversary=0.0, rule=0.0, interaction=0.0, noise=0.02, runs=5, base=0.8):
    """Cell values whose means are base + adversary a + rule r + interaction a r (a, r in
    {-1/2, +1/2}: learned and bidirectional +1/2), plus Gaussian noise per run."""
    values = {}
    for wind, sigma_rule in CELLS:
        a = 0.5 if wind == "learned" else -0.5
        r = 0.5 if sigma_rule == "bidirectional" else -0.5
        values[(wind, sigma_rule)] = list(base + adversary * a + rule * r + interaction * a * r
                                          + noise * rng.standard_normal(runs))
    return values


def test_the_contrasts_are_the_main_effects_and_the_difference_of_simple_effects():
    m = {("learned", "bidirectional"): 0.9, ("learned", "fixed"): 0.8, ("random", "bidirectional"): 0.7,
         ("random", "fixed"): 0.75}
    c = ablation.contrasts(m)
    assert c["adversary"] == pytest.approx(((0.9 - 0.7) + (0.8 - 0.75)) / 2)
    assert c["sigma rule"] == pytest.approx(((0.9 - 0.8) + (0.7 - 0.75)) / 2)
    assert c["interaction"] == pytest.approx((0.9 - 0.7) - (0.8 - 0.75))


@pytest.mark.parametrize("effect", ablation.EFFECTS)
def test_an_effect_put_in_is_found_and_the_others_are_not(effect):
    keyword = {"adversary": "adversary", "sigma rule": "rule", "interaction": "interaction"}[effect]
    values = synthetic(np.random.default_rng(1), **{keyword: 0.10})
    rows = ablation.factorial_effects(values, permutations=4000)
    found = rows[effect]
    assert found["estimate"] == pytest.approx(0.10, abs=0.03)
    assert found["ci_low"] > 0 and found["p"] < 0.01
    for other in set(ablation.EFFECTS) - {effect}:
        assert rows[other]["ci_low"] < 0 < rows[other]["ci_high"] and rows[other]["p"] > 0.05


def test_under_the_null_the_p_values_spread_evenly():
    """No adversary effect, no interaction (a sigma-rule effect present, which neither test may
    mistake for its own): over 300 synthetic reproductions about 5 % of p fall under 0.05."""
    rng = np.random.default_rng(7)
    p = {"adversary": [], "interaction": []}
    for _ in range(300):
        values = synthetic(rng, rule=0.05)
        p["adversary"].append(ablation.stratified_permutation_p(values, "adversary"))
        p["interaction"].append(ablation.interaction_permutation_p(values, permutations=1000, seed=int(rng.integers(1e9))))
    for name, ps in p.items():
        ps = np.array(ps)
        assert 0.01 <= np.mean(ps < 0.05) <= 0.10, name
        assert 0.40 <= np.mean(ps < 0.5) <= 0.60, name


def test_the_exact_p_of_a_main_effect_counts_every_relabelling_within_the_strata():
    rng = np.random.default_rng(3)
    values = {c: list(rng.normal(size=2)) for c in CELLS}
    observed = abs(ablation.contrasts({c: np.mean(v) for c, v in values.items()})["adversary"])
    count = total = 0
    for rule in itertools.product(*[list(itertools.combinations(range(4), 2))] * 2):  # a split per stratum
        m = {}
        for (idx, sigma_rule) in zip(rule, ("bidirectional", "fixed")):
            pool = values[("learned", sigma_rule)] + values[("random", sigma_rule)]
            m[("learned", sigma_rule)] = np.mean([pool[i] for i in idx])
            m[("random", sigma_rule)] = np.mean([pool[i] for i in range(4) if i not in idx])
        count += abs(ablation.contrasts(m)["adversary"]) >= observed - 1e-12
        total += 1
    assert total == 36 and ablation.stratified_permutation_p(values, "adversary") == pytest.approx(count / total)


def test_stage3_sigma_shares_the_stage_3_iterations_among_the_bins_and_the_cap():
    rows = [{"stage": "2", "sigma": "4.0", "env_step": "8192"}] + [
        {"stage": "3", "sigma": s, "env_step": str(8192 * (k + 2))} for k, s in enumerate(("3.5", "3.9", "6.99", "7.0"))]
    sigmas, shares, at_cap = ablation.stage3_sigma(rows)
    assert list(sigmas) == [3.5, 3.9, 6.99, 7.0] and at_cap == 0.25
    assert shares[0] == 0.5 and shares[-1] == 0.25 and shares.sum() + at_cap == pytest.approx(1.0)
