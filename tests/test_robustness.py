"""benchmarks/robustness.py end to end on its --quick path, its point bookkeeping, and viz.line_plot."""

from __future__ import annotations

import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from eventdc.errors import EventDCError
from eventdc.viz import PLOT_COLOURS, line_plot, nice_ticks
from trainkit import TINY, one_thread  # noqa: F401  (one thread: the autouse fixture)

ROOT = Path(__file__).resolve().parents[1]


def _load_benchmark():
    spec = importlib.util.spec_from_file_location("robustness_bench", ROOT / "benchmarks" / "robustness.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


rb = _load_benchmark()


# -- line_plot --------------------------------------------------------------------------------------
def _rows_cols(img: np.ndarray, colour) -> tuple[np.ndarray, np.ndarray]:
    return np.nonzero(np.all(img == np.array(colour, np.uint8), axis=-1))


def test_nice_ticks_are_round_and_cover_the_range():
    np.testing.assert_allclose(nice_ticks(0, 1), [0, 0.2, 0.4, 0.6, 0.8, 1.0])
    np.testing.assert_allclose(nice_ticks(1460, 2440), [1400, 1600, 1800, 2000, 2200, 2400])
    assert nice_ticks(3.0, 3.0) == [3.0]


def test_line_plot_puts_constant_series_at_their_heights():
    # y = 0, 1, 3 on a fixed 0..4 axis: the rows are linear in y whatever the margins are.
    series = [(f"y={y}", [0, 1, 2], [y, y, y]) for y in (0.0, 1.0, 3.0)]
    img = line_plot(series, y_range=(0, 4), legend=False, size=(400, 300))
    assert img.shape == (300, 400, 3) and img.dtype == np.uint8
    rows = []
    for k in range(3):
        r, c = _rows_cols(img, PLOT_COLOURS[k])
        assert len(r) > 50
        assert np.ptp(r) <= 8  # a horizontal line (with its markers)
        rows.append(np.median(r))
    assert (rows[0] - rows[1]) / (rows[1] - rows[2]) == pytest.approx(0.5, abs=0.03)


def test_line_plot_draws_a_straight_rising_line_and_breaks_it_at_nan():
    img = line_plot([("up", [0, 10], [0, 10])], legend=False)
    r, c = _rows_cols(img, PLOT_COLOURS[0])
    slope, icpt = np.polyfit(c, r, 1)
    assert slope < 0  # up the image as y grows
    assert np.abs(r - (slope * c + icpt)).max() < 4.5  # the line, 2 px wide, and the 3 px markers at its ends

    def widest_gap(ys):
        _, cols = _rows_cols(line_plot([("s", [0, 1, 2, 3], ys)], legend=False), PLOT_COLOURS[0])
        return np.diff(np.unique(cols)).max()

    assert widest_gap([1, 2, 1, 2]) == 1
    assert widest_gap([1, 2, math.nan, 2]) > 100  # no line from x=1 to x=3


def test_line_plot_refuses_bad_series():
    with pytest.raises(EventDCError, match="2 x values but 1"):
        line_plot([("a", [0, 1], [1])])
    with pytest.raises(EventDCError):
        line_plot([])


# -- sweep points -------------------------------------------------------------------------------------
def test_points_that_change_nothing_share_the_base_dataset():
    base = rb._as_dict(rb.BASE)
    assert rb.point_overrides("fullsyn-cpu", base, {"exposure_us": 8000}) == {}  # day's own exposure
    assert rb.point_overrides("fullsyn-cpu", base, {"event_shot_noise_hz": 0.0}) == {}  # the clean preset's
    assert rb.point_overrides("fullsyn-cpu", base, {"event_threshold_sigma": 0.03}) == {}
    assert rb.point_overrides("fullsyn-cpu", base, {"lidar_latency_us": 10000}) == {}
    night = {"lighting": "night", "exposure_us": 8000}
    assert rb.point_overrides("fullsyn-cpu", base, night) == night  # shorter than night's 25 ms
    assert rb.point_overrides("fullsyn-cpu", base, {"texture_contrast": 0.5}) == {"texture_contrast": 0.5}
    for sweep in rb.SWEEPS:
        assert len(sweep.points) >= 3 and len({p.value for p in sweep.points}) == len(sweep.points)


def test_bad_arguments_are_one_line_errors(tmp_path, capsys):
    assert rb.main(["--sweeps", "latency,wobble", "--method", "nearest", "--out", str(tmp_path)]) == 2
    assert "unknown sweep wobble" in capsys.readouterr().err
    assert rb.main(["--method", "no-such-method", "--quick", "--sweeps", "latency", "--out", str(tmp_path)]) == 2
    assert "unknown method" in capsys.readouterr().err
    assert rb.main(["--checkpoint", "no-such-weights", "--out", str(tmp_path)]) == 2
    assert "neither a checkpoint file nor the name of shipped pretrained weights" in capsys.readouterr().err
    assert rb.main(["--method", "nearest", "--label", "x", "--out", str(tmp_path)]) == 2
    assert "--label" in capsys.readouterr().err
    assert rb.main(["--method", "nearest", "--base", "texture_contrast=-1", "--out", str(tmp_path)]) == 2
    assert not (tmp_path / "data").exists()  # refused before anything is written


# -- end to end ---------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def untrained_tiny(tmp_path_factory) -> Path:
    """An untrained eventdc-tiny written by the real checkpoint writer."""
    from eventdc.checkpoint import save_checkpoint
    from eventdc.config import load_config
    from eventdc.models import build_model

    torch.manual_seed(0)
    model = build_model(TINY)
    path = tmp_path_factory.mktemp("ckpt") / "tiny.pt"
    save_checkpoint(path, {"model_spec": model.eventdc_spec, "model": model.state_dict(),
                           "config": load_config(None, [f"model.name={TINY}"])})
    return path


def test_quick_run_matches_an_independent_evaluation_and_resumes(tmp_path, untrained_tiny, capsys):
    from eventdc.runtime.scoring import evaluate_method, load_method
    from eventdc.io import read_png, read_yaml

    out = tmp_path / "rb"
    argv = ["--quick", "--sweeps", "calibration_rotation", "--base", "width=64", "height=32",
            "--checkpoint", str(untrained_tiny), "--label", "tiny", "--method", "nearest", "--out", str(out),
            "--workers", "1", "--no-progress"]
    assert rb.main(argv) == 0
    printed = capsys.readouterr().out
    report = json.loads((out / "robustness.json").read_text())
    rows = report["sweeps"]["calibration_rotation"]["rows"]
    assert [r["value"] for r in rows] == [0.0, 2.0]
    md = (out / "robustness.md").read_text()
    assert "benchmarks/robustness.py --quick --sweeps calibration_rotation" in md.splitlines()[2]
    assert "Machine: " in md and "Date: " in md
    assert md.strip() in printed
    for row in rows:
        data = out / "data" / row["point"]
        params = read_yaml(data / "synth.yaml")
        assert params["seed"] == 7 and params["config"].get("lidar_calib_rot_deg", 0.0) == row["value"]
        for label, method in (("tiny", load_method(str(untrained_tiny))), ("nearest", load_method(model="nearest"))):
            expected = evaluate_method(method, data, "test", progress=False)
            got = row["results"][label]
            for region in ("all", "dynamic"):
                assert got[region]["rmse_mm"] == pytest.approx(expected[region]["rmse_mm"], rel=1e-9)
                assert got[region]["mae_mm"] == pytest.approx(expected[region]["mae_mm"], rel=1e-9)
        res = row["results"]
        cell = f"| {row['text']} | {row['events_per_sample']:,.0f} | {res['tiny']['all']['rmse_mm']:.1f} | " \
               f"{res['tiny']['dynamic']['rmse_mm']:.1f} |"
        assert cell in md
        diff = res["tiny"]["all"]["rmse_mm"] - res["nearest"]["all"]["rmse_mm"]
        assert f"| {diff:+.1f} |" in md
        summary = (f"| Extrinsic rotation error | {row['text']} | {row['events_per_sample']:,.0f} | "
                   + " | ".join(f"{res[m][r]['rmse_mm']:.1f}" for m in ("tiny", "nearest") for r in ("all", "dynamic"))
                   + " |")
        assert summary in md
    assert rows[0]["results"]["nearest"]["all"]["rmse_mm"] != rows[1]["results"]["nearest"]["all"]["rmse_mm"]
    plot = read_png(out / "plots" / "calibration_rotation.png")
    assert plot.shape[:2] == (400, 640)
    assert report["gallery"] and all((out / c["file"]).is_file() for c in report["gallery"])
    panel = read_png(out / report["gallery"][0]["file"])
    assert panel.shape[1] == 4 * 64  # RGB, events, sparse, GT / both predictions, both errors

    # Resume: nothing is generated or evaluated again, the numbers are the same.
    stamps = {p: p.stat().st_mtime_ns for p in out.rglob("metrics.json")} | \
             {p: p.stat().st_mtime_ns for p in out.rglob("events.h5")}
    assert rb.main(argv) == 0
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    again = json.loads((out / "robustness.json").read_text())["sweeps"]["calibration_rotation"]["rows"]
    assert [r["results"] for r in again] == [r["results"] for r in rows]
