"""`harlac.py figures` rebuilds every PNG from a results folder."""

import csv
import os

import numpy as np
import pytest

import exposure as ex
import harlac
from figures import make_figures

EXPECTED = ("fig1_flowchart.png", "fig2_training.png", "fig3_sea_states.png", "eq_dryden.png", "eq_dr_wind.png",
            "eq_pm_spectrum.png", "eq_deck_motion.png", "eq_stage_ema.png", "eq_sigma_rule.png", "exposure.png")


def write(path, rows):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def synthetic_results(root, seeds=2):
    """Two seeds of harl-ac and dr and one of baseline-ss4, with every CSV a run folder holds,
    in the formats train / eval write (made up numbers, a few rows each)."""
    rng = np.random.default_rng(0)
    sea_states = (0, 4, 5, 7, 8, 10)
    for method, n in (("harl-ac", seeds), ("dr", seeds), ("baseline-ss4", 1)):
        for s in range(n):
            run = os.path.join(root, f"{method}-seed{s}")
            progress = []
            for i in range(1, 41):
                succ = min(0.95, i / 40 + rng.uniform(-0.05, 0.05))
                progress.append({"iteration": i, "env_step": i * 8192, "stage": min(3, i // 10),
                                 "sigma": 3.5 + rng.uniform(0, 1), "success": succ, "crash": (1 - succ) * 0.7,
                                 "timeout": (1 - succ) * 0.3})
            write(os.path.join(run, "progress.csv"), progress)
            write(os.path.join(run, "transitions.csv"),
                  [{"batch": k, "env_step": (10 * k + s) * 8192, "from_stage": k - 1, "to_stage": k, "r_bar": 0.61}
                   for k in (1, 2, 3)])
            write(os.path.join(run, "eval.csv"),
                  [{"sea_state": ss, "sigma": 0, "episodes": 64, "success": 0.85 - 0.05 * k + rng.uniform(0, 0.1),
                    "crash": 0.05 + 0.05 * k, "timeout": 0.05, "capture_time_s": 3.5} for k, ss in enumerate(sea_states)])
            for name, groups in (("exposure.csv", ("stage 2", "stage 3")),
                                 ("eval_exposure.csv", tuple(f"sea state {ss}" for ss in sea_states))):
                c = ex.Exposure(0.02)
                for g in groups:
                    c.counts.update({(g, q): rng.integers(0, 50, b) for q, (_, _, b) in ex.EXPOSURE_BINS.items()})
                c.write_csv(os.path.join(run, name))
    write(os.path.join(root, "scripted", "eval.csv"),
          [{"sea_state": ss, "sigma": 0, "episodes": 64, "success": 0.5, "crash": 0.3, "timeout": 0.2,
            "capture_time_s": 3.2} for ss in sea_states])


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def test_figures_writes_every_png(tmp_path, capsys):
    synthetic_results(str(tmp_path / "results"))
    harlac.main(["figures", "--results", str(tmp_path / "results"), "--out", str(tmp_path / "figs")])
    for name in EXPECTED:
        path = tmp_path / "figs" / name
        assert path.exists(), f"{name} not written"
        w, h = png_size(path)
        assert w >= 400 and h >= 250 and path.stat().st_size > 10_000, f"{name}: {w}x{h}, {path.stat().st_size} B"
    assert sorted(os.listdir(tmp_path / "figs")) == sorted(EXPECTED)


@pytest.mark.parametrize("victim", ["harl-ac-seed1/eval.csv", "dr-seed0/eval_exposure.csv", "dr-seed1/transitions.csv",
                                    "harl-ac-seed0/progress.csv"])
def test_figures_missing_csv_is_a_clear_error(tmp_path, capsys, victim):
    synthetic_results(str(tmp_path / "results"))
    os.remove(tmp_path / "results" / victim)
    code = harlac.main(["figures", "--results", str(tmp_path / "results"), "--out", str(tmp_path / "figs")])
    err = capsys.readouterr().err
    assert code == 1
    assert victim.split("/")[1] in err and "missing" in err and "python harlac.py" in err
    assert len(err.strip().splitlines()) == 1


def test_figures_without_the_scripted_reference_leave_its_line_out(tmp_path, capsys):
    synthetic_results(str(tmp_path / "results"))
    os.remove(tmp_path / "results" / "scripted" / "eval.csv")
    results = str(tmp_path / "results")
    path = make_figures.fig3_sea_states(make_figures.find_runs(results), results, str(tmp_path / "figs"))
    assert "no scripted reference line" in capsys.readouterr().out
    assert os.path.getsize(path) > 10_000


def test_a_run_without_training_exposure_is_left_out_of_that_figure(tmp_path, capsys):
    synthetic_results(str(tmp_path / "results"))
    os.remove(tmp_path / "results" / "dr-seed0" / "exposure.csv")
    path = make_figures.fig_exposure(make_figures.find_runs(str(tmp_path / "results")), str(tmp_path / "figs"))
    assert "dr-seed0 has no exposure.csv" in capsys.readouterr().out
    assert os.path.getsize(path) > 10_000


def test_fig1_flowchart_alone(tmp_path):
    """Fig. 1 needs no results: it is drawn from the method's structure."""
    path = make_figures.fig1_flowchart(str(tmp_path))
    assert png_size(path)[0] >= 600


def test_figures_without_runs_is_a_clear_error(tmp_path, capsys):
    assert harlac.main(["figures", "--results", str(tmp_path), "--out", str(tmp_path / "figs")]) == 1
    assert "no run folders" in capsys.readouterr().err


def test_fig2_mean_and_ci_over_seeds():
    """The band of Fig. 2 is bootstrap_ci over seeds at each env step, NaN seeds ignored (no
    interval for one seed): inside [0, 1] where a t interval would run past 1."""
    from summary import bootstrap_ci, mean_ci

    values = np.array([[[0.2, 0.1, 0.7]], [[0.4, 0.1, 0.5]], [[0.6, 0.1, 0.3]]])  # (seeds, M=1, 3)
    stats = make_figures.ci_band(values)
    assert stats.shape == (1, 3, 3)
    np.testing.assert_allclose(stats[0, 0], bootstrap_ci([0.2, 0.4, 0.6]))
    np.testing.assert_allclose(stats[0, 1], [0.1, 0.1, 0.1])
    assert np.isnan(make_figures.ci_band(values[:1])[0, 0, 1])
    near_one = np.array([[[1.0]], [[1.0]], [[0.7]], [[np.nan]]])
    mean, lo, hi = make_figures.ci_band(near_one)[0, 0]
    assert mean_ci([1.0, 1.0, 0.7])[2] > 1 and 0.7 <= lo <= mean <= hi <= 1.0
    assert (mean, lo, hi) == bootstrap_ci([1.0, 1.0, 0.7])


def test_a_run_still_short_of_its_budget_is_left_out(tmp_path, capsys):
    """An interrupted reproduction leaves run folders with a checkpoint short of the
    config's total_steps and no eval.csv: the figures skip them, and say so."""
    import json

    import torch

    synthetic_results(str(tmp_path / "results"))
    run = tmp_path / "results" / "baseline-ss4-seed1"
    write(str(run / "progress.csv"), [{"iteration": 1, "env_step": 8192, "stage": 3, "sigma": 4.0,
                                       "success": 0.5, "crash": 0.3, "timeout": 0.2}])
    (run / "config.json").write_text(json.dumps({"total_steps": 20_000_000}))
    torch.save({"env_step": 8192}, run / "checkpoint.pt")
    runs = make_figures.find_runs(str(tmp_path / "results"))
    assert "baseline-ss4-seed1 is trained 8,192 of 20,000,000 steps: left out" in capsys.readouterr().out
    assert str(run) not in runs["baseline-ss4"] and len(runs["baseline-ss4"]) == 1
    assert os.path.getsize(make_figures.fig3_sea_states(runs, str(tmp_path / "results"), str(tmp_path / "figs"))) > 10_000


def attack_rows(method, success):
    return [{"method": method, "wind": w, "sigma": 7.0, "decision_steps": 25, "episodes": 64, "success": s,
             "crash": 0.0, "timeout": 1 - s, "checkpoint_step": 163840} for w, s in success.items()]


def test_attack_png_is_drawn_from_the_runs_attack_csv(tmp_path, capsys):
    results = tmp_path / "results"
    synthetic_results(str(results))
    write(str(results / "harl-ac-seed0" / "attack.csv"), attack_rows("harl-ac", {"zero": 0.9, "push-away": 0.7, "fresh": 0.5}))
    write(str(results / "dr-seed0" / "attack.csv"), attack_rows("dr", {"zero": 0.95, "push-away": 0.8, "fresh": 0.6}))
    assert harlac.main(["figures", "--results", str(results), "--out", str(tmp_path / "figs")]) == 0
    w, h = png_size(tmp_path / "figs" / "attack.png")
    assert w >= 400 and h >= 250
    os.remove(results / "dr-seed0" / "attack.csv")
    code = harlac.main(["figures", "--results", str(results), "--out", str(tmp_path / "figs"),
                        "--attack", str(results / "dr-seed0")])
    err = capsys.readouterr().err
    assert code == 1 and "attack.csv is missing" in err and "python harlac.py attack" in err
    assert len(err.strip().splitlines()) == 1


def test_the_adversary_figures_draw_the_diagnostics_and_the_snapshot_attacks(tmp_path):
    """adversary_training.png from progress.csv's wind columns (stages 2-3 only), and
    adversary_stage3.png from attack.csv rows of two snapshots; without them, one-line
    MissingResults naming what makes them."""
    from figures.adversary import adversary_stage3, adversary_training, snapshot_success

    import adversary as adv
    run = str(tmp_path / "harl-ac-seed0")
    rows = [{"iteration": i, "env_step": i * 8192, "stage": 2 if i > 5 else 1,
             **{k: (0.1 * i if i > 5 else "") for k in adv.DIAGNOSTIC_KEYS}} for i in range(1, 11)]
    write(os.path.join(run, "progress.csv"), rows)
    winds = ("zero", "push-away", "dr", "learned", "worst-corner")
    attack_rows = [{"method": "harl-ac", "wind": w, "sigma": 7.0, "success": 0.5 + 0.01 * k + 0.1 * j,
                    "checkpoint_step": step} for j, step in enumerate((100, 200)) for k, w in enumerate(winds)]
    write(os.path.join(run, "attack.csv"), attack_rows)
    lines = snapshot_success(run)
    np.testing.assert_array_equal(lines["worst-corner"][0], [100, 200])
    np.testing.assert_allclose(lines["best-scripted"][1], [51.0, 61.0])  # push-away, the lowest scripted
    out = tmp_path / "figs"
    assert os.path.getsize(adversary_training({"harl-ac": [run]}, str(out))) > 10_000
    assert os.path.getsize(adversary_stage3({"harl-ac": [run]}, str(out))) > 10_000
    bare = str(tmp_path / "dr-seed0")
    write(os.path.join(bare, "progress.csv"), [{"iteration": 1, "env_step": 8192, "stage": 0}])
    write(os.path.join(bare, "attack.csv"), attack_rows[:5])  # one checkpoint: no line to draw
    for figure in (adversary_training, adversary_stage3):
        with pytest.raises(make_figures.MissingResults, match="harlac.py|train"):
            figure({"dr": [bare]}, str(out))


def test_ablation_cells_plots_the_ablations_cell_means_from_the_committed_runs(tmp_path, monkeypatch):
    """ablation_cells.png on the committed runs: a panel per outcome of experiments.ablation but
    the attack's (eval at sea states 7 / 8 / 10, the sweep's V_max 18 m/s column), each with the 4
    cells' means, in %, equal to the experiment's (effects.csv), and each cell's 5 runs as dots,
    on an axis zoomed to them."""
    from figures import ablation as figure
    from runs import read_csv

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    effects = {r["outcome"]: r for r in read_csv(os.path.join(root, "results", "experiments", "ablation", "effects.csv"))
               if not r["outcome"].startswith("attack")}
    drawn, save = [], figure.save
    monkeypatch.setattr(figure, "save", lambda fig, out, name: drawn.append(fig) or save(fig, out, name))
    path = figure.ablation_cells(make_figures.find_runs(os.path.join(root, "results")), str(tmp_path))
    assert os.path.basename(path) == "ablation_cells.png" and png_size(path)[0] >= 800
    panels = {ax.get_gid(): ax for ax in drawn[0].get_axes() if ax.get_gid()}
    assert list(panels) == list(effects) and len(panels) == 8
    cells = {"learned": ("harl-ac-fixed-sigma", "harl-ac"), "random": ("dr", "dr-bidirectional-sigma")}  # fixed, bidir
    for outcome, ax in panels.items():
        lines = {line.get_gid(): line for line in ax.get_lines() if line.get_gid()}
        means = [lines[f"means {w}"] for w in cells]
        assert sum(len(line.get_ydata()) for line in means) == 4, outcome
        for wind, methods in cells.items():
            expected = [100 * float(effects[outcome][f"mean_{m}"]) for m in methods]
            np.testing.assert_allclose(lines[f"means {wind}"].get_ydata(), expected, err_msg=outcome)
            for rule, mean in zip(("fixed", "bidirectional"), expected):
                dots = lines[f"runs {wind} {rule}"].get_ydata()
                assert len(dots) == 5 and np.mean(dots) == pytest.approx(mean)
                low, high = ax.get_ylim()
                assert low < min(dots) and max(dots) < high and high - low < 40, outcome  # zoomed to the runs


def test_ablation_cells_without_the_cells_runs_names_them(tmp_path):
    synthetic_results(str(tmp_path / "results"))
    from figures.ablation import ablation_cells

    with pytest.raises(make_figures.MissingResults, match="harl-ac-fixed-sigma, dr-bidirectional-sigma.*reproduce"):
        ablation_cells(make_figures.find_runs(str(tmp_path / "results")), str(tmp_path / "figs"))
