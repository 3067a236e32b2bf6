"""The docs' printed outputs are what their commands print.

Every plain code block of the README (an output block) follows a bash block of the one command
that prints it; each command runs here, on a budget where it is long, and its output is
compared with the block in the columns that do not drift across CPUs (the README names them):
a training log's first row (before any update) in every column but ``steps/s``, the iteration
and ``env_step`` of every row and the run's last line's steps; ``eval``'s sea state, sigma and
episodes exactly and its rates within three binomial standard errors; a refusal's line exactly;
the env example's counts exactly and its rewards within 1%. The headline tables of the README
and RESULTS.md are what ``reproduce --summarize-only --markdown``, ``experiments.claim``,
``experiments.per_run_table`` and ``experiments.stage3_sigma`` print from the committed CSVs
(and the held-out winds' README what ``experiments.heldout`` prints),
run on a folder of links to the committed run folders (so nothing under ``results/`` is
written).
"""

import importlib
import math
import os
import re
import runpy
import shlex
import sys

import pytest

import config
import harlac
import runs
import task

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TRAIN_BUDGET = ["--total-steps", "1", "--no-progress"]  # one iteration: the first row
ROW = re.compile(r"^ *\d+ +[\d,]+ ")  # a training log's row: iteration, env_step, ...


def doc(name):
    with open(os.path.join(ROOT, name), encoding="utf-8") as f:
        return f.read()


def fenced_blocks(text):
    """(info string, lines) of every fenced code block of a markdown text, in order."""
    blocks, info, body = [], None, []
    for line in text.splitlines():
        if line.startswith("```"):
            if info is None:
                info, body = line[3:].strip(), []
            else:
                blocks.append((info, body))
                info = None
        elif info is not None:
            body.append(line)
    return blocks


def readme_outputs(text=None):
    """(command, output lines) of each output block of the README: a plain block whose previous
    block is a bash block of one command. A plain block after anything else is an error."""
    blocks = fenced_blocks(doc("README.md") if text is None else text)
    pairs = []
    for k, (info, body) in enumerate(blocks):
        if info == "":
            before = blocks[k - 1] if k else ("", [])
            assert before[0] == "bash" and len(before[1]) == 1, f"output block {body[:1]} follows no one command"
            pairs.append((before[1][0], body))
    return pairs


def refused_commands(text=None):
    """The README's commands whose shown output is a one-line refusal (``harlac.py <cmd>: ...``)."""
    return [cmd for cmd, out in readme_outputs(text) if len(out) == 1 and out[0].startswith("harlac.py ")]


def fields(line):
    return line.split()


def mask_digits(line):
    return re.sub(r"\d", "#", line)


def check_train_log(shown, printed, total_steps):
    """A README training block against a one-iteration run of the same command."""
    shown_rows = [l for l in shown if ROW.match(l)]
    printed_rows = [l for l in printed if ROW.match(l)]
    head = [l for l in shown if l.strip().startswith("iter ")]
    assert head and head[0] in printed, f"header {head} not printed: {printed[:3]}"
    threads = [l for l in shown if l.startswith("torch threads")]
    assert [mask_digits(l) for l in threads] == [mask_digits(l) for l in printed if l.startswith("torch threads")]
    assert fields(shown_rows[0])[:-1] == fields(printed_rows[0])[:-1], (shown_rows[0], printed_rows[0])
    per_iteration = config.TrainConfig().num_envs * config.TrainConfig().rollout_steps
    for row in shown_rows:
        it, step = fields(row)[:2]
        assert int(step.replace(",", "")) == int(it) * per_iteration, row
    last = fields(shown_rows[-1])
    assert int(last[0]) == math.ceil(total_steps / per_iteration), f"the run ends at iteration {last[0]}"
    end = [l for l in shown if l.startswith("run folder ")]
    assert end and f": {last[1]} env steps, stage {last[2]}," in end[0], end


def check_eval_table(shown, printed):
    """sea state, sigma, episodes exactly; rates within 3 binomial standard errors (+ one episode)."""
    assert shown[0] == printed[0] and shown[-1] == printed[-1], (shown, printed)
    for a, b in zip(shown[1:-1], printed[1:-1], strict=True):
        a, b = fields(a), fields(b)
        assert a[:3] == b[:3], (a, b)
        n = int(a[2])
        for x, y in zip(map(float, a[3:6]), map(float, b[3:6])):
            se = math.sqrt(max(y * (1 - y), 1 / n) / n)
            assert abs(x - y) <= 3 * se + 1 / n, f"rate {x} shown, {y} printed"


def check_env_example(shown, printed):
    """The counts and the slice line exactly; the reward statistics within 1%."""
    assert len(shown) == len(printed)
    for a, b in zip(shown, printed):
        if a.startswith("Team "):
            xs = [float(v) for v in re.findall(r"-?\d+\.\d+", a)]
            ys = [float(v) for v in re.findall(r"-?\d+\.\d+", b)]
            assert len(xs) == len(ys) == 3 and all(abs(x - y) <= 0.01 * abs(y) for x, y in zip(xs, ys)), (a, b)
        else:
            assert a == b, (a, b)


def run_main(argv, capsys):
    """harlac.main(argv): (exit status, stdout lines, stderr lines), PyBullet's banner left out."""
    try:
        code = harlac.main(argv)
    except SystemExit as e:
        code = e.code
    out = capsys.readouterr()
    lines = lambda s: [l for l in s.splitlines() if not l.startswith("pybullet build time")]  # noqa: E731
    return code, lines(out.out), lines(out.err)


@pytest.fixture
def scratch(tmp_path, monkeypatch):
    """A working folder whose results/ is a link to the committed one (read, never written)."""
    os.symlink(os.path.join(ROOT, "results"), tmp_path / "results")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_every_output_block_follows_its_command():
    pairs = readme_outputs()
    assert len(pairs) >= 5 and len(pairs) == sum(info == "" for info, _ in fenced_blocks(doc("README.md")))
    kinds = {shlex.split(cmd)[2] if cmd.startswith("python harlac.py") else cmd for cmd, _ in pairs}
    assert {"train", "eval", "python examples/step_env.py"} <= kinds, kinds


def test_the_readme_training_blocks_are_what_train_prints(scratch, capsys):
    blocks = [(shlex.split(c)[2:], out) for c, out in readme_outputs() if c.startswith("python harlac.py train")]
    assert len(blocks) >= 2
    for argv, shown in blocks:
        code, out, err = run_main(argv + TRAIN_BUDGET, capsys)
        assert code in (0, None), err[-3:]
        total = int(argv[argv.index("--total-steps") + 1])
        check_train_log(shown, out, total)


def test_the_readme_eval_blocks_are_what_eval_prints(scratch, capsys):
    blocks = [(shlex.split(c)[2:], out) for c, out in readme_outputs() if c.startswith("python harlac.py eval")]
    refused = set(refused_commands())
    assert blocks and any(shlex.join(["python", "harlac.py", *a]) in refused for a, _ in blocks)
    for argv, shown in blocks:
        code, out, err = run_main(argv + ["--no-progress"], capsys)
        if shlex.join(["python", "harlac.py", *argv]) in refused:
            assert code == 1 and err == shown, err
        else:
            assert code in (0, None), err[-3:]
            check_eval_table(shown, out)


def test_the_readme_env_example_block_is_what_it_prints(capsys, monkeypatch):
    (shown,) = [out for c, out in readme_outputs() if c == "python examples/step_env.py"]
    monkeypatch.chdir(ROOT)
    monkeypatch.setattr(sys, "argv", ["step_env.py"])
    runpy.run_path(os.path.join(ROOT, "examples", "step_env.py"), run_name="__main__")
    check_env_example(shown, [l for l in capsys.readouterr().out.splitlines() if not l.startswith("pybullet")])


def test_a_changed_digit_fails_the_check():
    """The checks above fail on a block with one digit changed (the first row's r_A; a rate)."""
    (cmd, shown), = [(c, o) for c, o in readme_outputs() if c.startswith("python harlac.py train --total-steps 100000")]
    row = next(k for k, l in enumerate(shown) if ROW.match(l))
    edited = shown[:row] + [re.sub(r"(\d)(?=\s+[\d,]+$)", lambda m: str((int(m.group(1)) + 1) % 10), shown[row])] \
        + shown[row + 1:]
    with pytest.raises(AssertionError):
        check_train_log(edited, shown, 100000)
    check_train_log(shown, shown, 100000)
    table = ["sea state  sigma episodes  success  crash  timeout capture s", "  4   4.00  64  0.984  0.000  0.016  3.24", "x"]
    with pytest.raises(AssertionError):
        check_eval_table(table, [table[0], table[1].replace("0.984", "0.784"), "x"])


# ----------------------------------------------------------------- the headline tables
def tables(text):
    """Each block of consecutive Markdown table lines of a printed text, as one string."""
    out, cur = [], []
    for line in text.splitlines() + [""]:
        if line.startswith("|"):
            cur.append(line)
        elif cur:
            out.append("\n".join(cur))
            cur = []
    return out


@pytest.fixture(scope="module")
def linked(tmp_path_factory):
    """Folders of links to the committed run folders: the reproduction's and the single agent's."""
    root = tmp_path_factory.mktemp("linked")
    for name, source in (("results", os.path.join(ROOT, "results")),
                         ("single-wind", os.path.join(ROOT, "results", "experiments", "single-wind"))):
        os.makedirs(root / name)
        for run in sorted(os.listdir(source)):
            if re.fullmatch(r"[a-z0-9-]+-seed\d", run):
                os.symlink(os.path.join(source, run), root / name / run)
    return root


def printed(capsys, fn, *args):
    fn(*args)
    return capsys.readouterr().out


def test_the_summary_tables_are_what_reproduce_prints(linked, capsys):
    argv = ["reproduce", "--summarize-only", "--markdown", "--no-progress"]
    code, out, _ = run_main(argv + ["--out", str(linked / "results")], capsys)  # every method of reproduce
    assert code == 0
    results = doc("RESULTS.md")
    made = tables("\n".join(out))
    assert len(made) == 3 and [t for t in made if t not in results] == []
    code, single, _ = run_main(argv + ["--methods", "harl-ac", "--wind-happo", "members=1",
                                       "--out", str(linked / "single-wind")], capsys)
    assert code == 0
    glance = doc("README.md").split("## Results at a glance", 1)[1].split("\n## ", 1)[0].splitlines()

    def means(lines, label):
        row = next(l for l in lines if l.startswith(f"| {label} "))
        return [c.split()[0] for c in row.strip("|").split(" | ")[1:]]

    shown = [m for m in claim_labels() if m in task.VARIANTS or any(l.startswith(f"| {m} (5) ") for l in out)]
    for method, name in ((m, claim_labels()[m]) for m in shown):  # the reproduction's, and a kit variant's with 5 runs
        assert f"| {name} (5) | " + " | ".join(means(out, f"{method} (5)")) + " |" in glance, name
    assert "| HARL-AC, single wind agent (5) | " + " | ".join(means(single, "harl-ac (5)")) + " |" in glance
    code, variant, _ = run_main(argv + ["--methods", VARIANT, "--out", str(linked / "results")], capsys)
    assert code == 0
    assert [t for t in tables("\n".join(variant)) if t not in doc(VARIANT_DOC)] == [], f"a table not in {VARIANT_DOC}"
    if any(line.startswith(f"| {VARIANT} (5) ") for line in variant):  # the glance shows it once its 5 runs are in
        assert f"| {claim_labels()[VARIANT]} (5) | " + " | ".join(means(variant, f"{VARIANT} (5)")) + " |" in glance
    paper = zip(means(out, "paper, harl-ac"), means(out, "paper, dr"))
    assert "| paper: HARL-AC / DR | " + " | ".join(f"{a} / {b}" for a, b in paper) + " |" in glance


VARIANT = "harl-ac-gust-corners"  # the kit's variant whose account is VARIANT_DOC
VARIANT_DOC = "results/experiments/gusting-variant/README.md"


def claim_labels():
    """Method -> its label in the tables (experiments.claim's)."""
    return importlib.import_module("experiments.claim.__main__").METHOD_LABELS


def test_the_claim_tables_are_what_experiments_claim_prints(linked, capsys):
    claim = importlib.import_module("experiments.claim.__main__")
    res = str(linked / "results")
    every = None  # each table the claim prints: eval, map, an attack table per wind model both sides played
    for a, b, shown, where in ((None, None, every, "RESULTS.md"), (None, "baseline-ss4", (0, 2), "RESULTS.md"),
                               (None, f"{linked / 'single-wind'}:harl-ac", (0, 2),
                                "results/experiments/single-wind/README.md"),
                               ("harl-ac-fixed-sigma", None, (0,), "RESULTS.md"),
                               ("harl-ac-fixed-sigma", None, every, "results/experiments/ablation/README.md"),
                               ("dr-bidirectional-sigma", None, every, "results/experiments/ablation/README.md"),
                               (VARIANT, None, every, VARIANT_DOC), (VARIANT, "harl-ac", every, VARIANT_DOC)):
        text = printed(capsys, claim.main, res, a, b)
        made = tables(text)
        models = {r["comparison"] for r in runs.read_csv(claim.csv_path(res, claim.side(a or claim.A, res), claim.side(b or claim.B, res))) if r["comparison"].startswith("attack")}
        assert len(made) == 2 + len(models) and len(models) >= 1
        want = made if shown is every else [made[k] for k in shown]
        assert [t for t in want if t not in doc(where)] == [], f"--a {a} --b {b or 'dr'}: a table not in {where}"
        cells = next(line for line in text.splitlines() if line.startswith("Of 25 cells"))
        assert cells in doc(where), cells


def test_the_ablation_tables_are_what_experiments_ablation_prints(linked, capsys, tmp_path):
    module = importlib.import_module("experiments.ablation.__main__")
    made = tables(printed(capsys, module.main, str(linked / "results"), str(tmp_path)))
    assert len(made) == 2 and [t for t in made if t not in doc("RESULTS.md")] == []


def test_the_heldout_tables_are_what_experiments_heldout_prints(linked, capsys, tmp_path):
    """results/experiments/heldout/README.md holds the tables and the counts of conditions ahead
    and behind that `python -m experiments.heldout` prints from the run folders' heldout.csv."""
    module = importlib.import_module("experiments.heldout.__main__")
    text = printed(capsys, module.main, str(linked / "results"), str(tmp_path))
    where = "results/experiments/heldout/README.md"
    made, counts = tables(text), [line for line in text.splitlines() if line.startswith("Of ")]
    assert len(made) >= 2 and [t for t in made if t not in doc(where)] == [], f"a table not in {where}"
    assert counts and [c for c in counts if c not in doc(where)] == [], f"a count not in {where}"


def test_the_variants_heldout_tables_and_gate_are_what_their_commands_print(linked, capsys, tmp_path):
    """The kit's variant's account holds ``experiments.heldout --a VARIANT --b dr harl-ac``'s
    tables and counts, and the table of ``experiments.gate`` over its 5 runs (read, not played)."""
    heldout = importlib.import_module("experiments.heldout.__main__")
    text = printed(capsys, heldout.main, str(linked / "results"), str(tmp_path), VARIANT, ("dr", "harl-ac"))
    made, counts = tables(text), [line for line in text.splitlines() if line.startswith("Of ")]
    assert len(made) == 2 and [t for t in made + counts if t not in doc(VARIANT_DOC)] == []
    gate = importlib.import_module("experiments.gate.__main__")
    per_run = {f"{VARIANT}-seed{k}": gate.snapshot_rows(os.path.join(ROOT, "results", f"{VARIANT}-seed{k}"), gate.EPISODES)[0]
               for k in range(5)}
    assert gate.gate_table(per_run, gate.EPISODES) in doc(VARIANT_DOC)


def test_the_wind_search_tables_are_what_experiments_wind_search_prints(capsys):
    """results/experiments/wind-search/README.md holds the tables and counts that `python -m
    experiments.wind_search` prints from the committed attack.csv files and snapshots."""
    module = importlib.import_module("experiments.wind_search.__main__")
    text = printed(capsys, module.main, [])
    where = "results/experiments/wind-search/README.md"
    made, counts = tables(text), [line for line in text.splitlines() if line.startswith(("Of ", "the run's own"))]
    assert len(made) >= 2 and [t for t in made if t not in doc(where)] == [], f"a table not in {where}"
    assert [c for c in counts if c not in doc(where)] == [], f"a count not in {where}"


@pytest.mark.parametrize("name", ["per_run_table", "stage3_sigma"])
def test_the_per_run_tables_are_what_their_experiments_print(linked, capsys, name):
    module = importlib.import_module(f"experiments.{name}.__main__")
    (table,) = tables(printed(capsys, module.main, str(linked / "results")))
    assert table in doc("RESULTS.md"), f"python -m experiments.{name}: its table is not in RESULTS.md"


def test_stage3_sigma_reads_the_stage_3_rows():
    """experiments.stage3_sigma: the stage's first step, the last step below the cap, the share of
    its iterations below and the mean, from stage 3's rows only."""
    module = importlib.import_module("experiments.stage3_sigma.__main__")
    rows = [{"env_step": str(s), "stage": str(st), "sigma": str(sig)}
            for s, st, sig in ((1, 2, 2.0), (2, 3, 7.0), (3, 3, 3.5), (4, 3, 5.0), (5, 3, 7.0))]
    assert module.stage_sigma(rows) == (2, 4, 0.5, 5.625)
    assert module.stage_sigma([dict(r, sigma="7.0") for r in rows])[1:3] == (None, 0.0)
