"""Results are never silently replaced: `eval`, `sweep` and `play` refuse to write over a file
of other conditions without --overwrite (one line naming the flag to change and --overwrite),
write the same conditions again, and replace with --overwrite."""

import pytest
from PIL import Image

import harlac
import runs
import train


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    cfg, _, _, _ = harlac.parse_train_args(["--num-envs", "4", "--rollout-steps", "16", "--wind-decision-steps", "4",
                                            "--total-steps", "64", "--out", str(out)])
    train.train(cfg, progress=False)
    return out


def refused(capsys, argv, flag):
    """Runs ``harlac.main(argv)``, which must stop with one line naming ``flag`` and --overwrite."""
    with pytest.raises(SystemExit) as stop:
        harlac.main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert stop.value.code == 1 and len(err) == 1, err
    assert f"another {flag}, or --overwrite" in err[0], err[0]
    return err[0]


def contents(folder):
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def test_eval_keeps_an_eval_csv_of_other_conditions(tiny_run, tmp_path, capsys):
    out = tmp_path / "eval"
    ev = ["eval", str(tiny_run), "--num-envs", "4", "--no-progress", "--out", str(out)]
    assert harlac.main(ev + ["--episodes", "4", "--sea-states", "0", "5"]) == 0
    assert harlac.main(ev + ["--episodes", "3", "--sea-states", "5", "0"]) == 0  # the same 4 counted episodes
    before = contents(out)
    for other in (["--episodes", "8", "--sea-states", "0", "5"], ["--episodes", "4", "--sea-states", "0"],
                  ["--episodes", "4", "--sea-states", "4"]):
        line = refused(capsys, ev + other, "--out")
        assert line.startswith(f"harlac.py eval: {out / 'eval.csv'} holds results of other conditions (sea state")
        assert contents(out) == before
    (out / "eval.csv").unlink()  # the histograms alone still name their sea states
    refused(capsys, ev + ["--episodes", "4", "--sea-states", "4"], "--out")
    assert harlac.main(ev + ["--episodes", "4", "--sea-states", "4", "--overwrite"]) == 0
    assert [r["sea_state"] for r in runs.read_csv(out / "eval.csv")] == ["4"]


def test_sweep_keeps_a_sweep_csv_of_other_conditions(tiny_run, tmp_path, capsys):
    out = tmp_path / "sweep.csv"
    sw = ["sweep", str(tiny_run), "--sigma", "0", "--num-envs", "4", "--no-progress", "--out", str(out)]
    assert harlac.main(sw + ["--v-max", "13", "--episodes", "4"]) == 0
    assert harlac.main(sw + ["--v-max", "13", "--episodes", "4"]) == 0
    before = out.read_bytes()
    for other in (["--v-max", "8", "--episodes", "4"], ["--v-max", "13", "--episodes", "8"]):
        assert "V_max 13" in refused(capsys, sw + other, "--out")
        assert out.read_bytes() == before
    assert harlac.main(sw + ["--v-max", "8", "--episodes", "4", "--overwrite"]) == 0
    assert [r["v_max"] for r in runs.read_csv(out)] == ["8.0"]


def test_play_keeps_a_gif_that_shows_something_else(tiny_run, tmp_path, capsys):
    gif = tmp_path / "play.gif"
    pl = ["play", str(tiny_run), "--sea-state", "0", "--gif", str(gif)]
    assert harlac.main(pl) == 0
    with Image.open(gif) as im:
        assert f"{tiny_run}, checkpoint 64, sea state 0, 1 episode(s), seed 0" in im.info["comment"].decode()
    assert harlac.main(pl) == 0  # the same run and flags: written again
    before = gif.read_bytes()
    assert "seed 0" in refused(capsys, pl + ["--seed", "1"], "--gif")
    assert gif.read_bytes() == before
    Image.new("RGB", (8, 8)).save(gif)  # a GIF that names nothing, such as a figure of the docs
    assert "something it does not name" in refused(capsys, pl, "--gif")
    assert harlac.main(pl + ["--seed", "1", "--overwrite"]) == 0
    with Image.open(gif) as im:
        assert im.info["comment"].decode().endswith("seed 1")
