"""The README's equation index: every name exists and its test refers to it."""

import importlib
import os
import re

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIGURES = ("fig1_flowchart.png", "fig2_training.png", "fig3_sea_states.png", "eq_dryden.png", "eq_dr_wind.png",
           "eq_pm_spectrum.png", "eq_deck_motion.png", "eq_stage_ema.png", "eq_sigma_rule.png", "exposure.png",
           "play.gif")


def index_rows():
    with open(os.path.join(ROOT, "README.md")) as f:
        text = f.read()
    section = text.split("## Equation index", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("| ") and not line.startswith("| paper")]
    return [[cell.strip() for cell in re.split(r"(?<!\\)\|", r)[1:-1]] for r in rows]


def resolve(dotted):
    parts = dotted.split(".")
    for k in range(len(parts), 0, -1):  # the longest importable module prefix, then attributes
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ImportError:
            continue
        for attr in parts[k:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(dotted)


def test_every_indexed_function_exists_and_is_tested():
    rows = index_rows()
    assert len(rows) >= 30
    for paper, what, code, tests, figure in rows:
        names = re.findall(r"`([\w.]+)`", code)
        test_files = re.findall(r"`(tests/[\w.]+)`", tests)
        assert names and test_files, f"row {paper} / {what}: no code or no test"
        sources = ""
        for t in test_files:
            with open(os.path.join(ROOT, t)) as f:
                sources += f.read()
        for name in names:
            resolve(name)
            leaf = name.split(".")[-1]  # used in test code: an attribute, a call or an index
            used = rf"\.{leaf}\b|\b{leaf}\s*[(\[]"
            assert re.search(used, sources), f"{name} ({paper}): not used in {test_files}"
        for fig in re.findall(r"`figures/([\w.]+)`", figure):
            assert fig in FIGURES, f"{fig} is not a figure the kit makes"


def test_index_covers_every_equation_algorithm_and_table_of_the_paper():
    """The paper's labelled equations, Algorithm 1 and Tables 1-4 each have a row."""
    papers = " ".join(r[0] for r in index_rows())
    for ref in ("eq. sea state", "eq. PM spectrum", "eq. EMA", "eq. bidirectional sigma", "Alg. 1", "Table 1",
                "Table 2", "Table 3", "Table 4", "Fig. 1", "Fig. 2", "Fig. 3"):
        assert ref in papers, f"{ref} has no row in the equation index"


def test_the_index_names_every_reward_function_and_term():
    """Every public function of rewards.py and every weighted term of RewardWeights (the kit's
    crash_penalty marked as its own) appears in the equation index's code column."""
    import inspect

    import rewards

    rows = index_rows()
    named = {n for r in rows for n in re.findall(r"`([\w.]+)`", r[2])}
    functions = {f"rewards.{name}" for name, f in inspect.getmembers(rewards, inspect.isfunction)
                 if f.__module__ == "rewards" and not name.startswith("_")}
    terms = {f"rewards.RewardWeights.{t}" for t in rewards.TEAM_A_TERMS + rewards.TEAM_B_TERMS}
    terms = {t for t in terms if t.split(".")[-1] not in {n.split(".")[-1] for n in functions}}
    assert functions <= named, f"not in the index: {sorted(functions - named)}"
    assert terms <= named, f"not in the index: {sorted(terms - named)}"
    own = [r for r in rows if "`rewards.RewardWeights.crash_penalty`" in r[2]]
    assert own and "the kit's own" in own[0][0]
