"""`eventdc demo`: shipped weights and baselines on an engine scene; metrics.json equals a re-score; the panel."""

import contextlib
import io
import json
import shutil

import cv2
import numpy as np
import pytest

from trainkit import one_thread  # noqa: F401  (autouse)
from eventdc import pretrained
from eventdc.checkpoint import save_checkpoint
from eventdc.cli import main
from eventdc.config import load_config
from eventdc.datasets import EventDCDataset
from eventdc.demo import DEFAULT_SEED, NON_LEARNED, compile_ahead, scene_folder, scene_rendered, zoom_box
from eventdc.runtime.scoring import quantize_depth
from eventdc.metrics import MetricAccumulator
from eventdc.models import build_model
from eventdc.models.baselines import nearest_fill
from eventdc.synth.toy import ToyScene, ToySceneConfig

SIZE = (64, 32)  # W, H: EventDC's multiple of 32; the engine scene at a tiny resolution
FRAMES = 2
SEQUENCES = 2  # two scenes: the table averages over every frame of both


def untrained_checkpoint(path, model_name):
    """A checkpoint of an untrained ``model_name`` written by the real writer (what `pretrained add` takes)."""
    model = build_model(model_name)
    config = load_config(None, [f"model.name={model_name}"])
    save_checkpoint(path, {"config": config, "model_spec": model.eventdc_spec, "model": model.state_dict(),
                           "ema": None, "step": 0, "event_channels": 5, "event_window_us": [-15000, 15000]})
    return path


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory):
    """One demo run with two shipped models (eventdc-tiny and s2d-cpu) in a temporary weights folder:
    (out folder, its argv, what it printed)."""
    tmp = tmp_path_factory.mktemp("demo")
    weights = tmp / "weights"
    for name, model in (("tiny-demo", "eventdc-tiny"), ("s2d-demo", "s2d-cpu")):
        pretrained.add_pretrained(name, untrained_checkpoint(tmp / f"{name}.pt", model), weights_dir=weights)
    pretrained.add_pretrained("hidden", tmp / "s2d-demo.pt", demo=False, weights_dir=weights)
    out = tmp / "out"
    argv = ["demo", "--out", str(out), "--size", f"{SIZE[0]}x{SIZE[1]}", "--frames", str(FRAMES),
            "--sequences", str(SEQUENCES), "--weights-dir", str(weights), "--no-progress"]
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(argv) == 0
    return out, argv, printed.getvalue()


def test_demo_metrics_equal_a_rescore_of_its_predictions(demo_run):
    out, _, printed = demo_run
    assert "shipped EventDC weights: tiny-demo" in printed and "no shipped EventDC weights" not in printed
    results = json.loads((out / "metrics.json").read_text())
    assert list(results) == ["tiny-demo", "s2d-demo", *NON_LEARNED]  # EventDC first; 'hidden' is demo: false
    (scene,) = out.glob("scene-*")
    for method, res in results.items():
        d = out / "predictions" / scene.name / method
        rescored = out.parent / f"rescore-{method}.json"
        assert main(["metrics", "--pred", str(d / "pred"), "--gt", str(d / "gt"), "--motion", str(d / "motion"),
                     "--sparse", str(d / "sparse"), "--json", str(rescored)]) == 0
        assert res == json.loads(rescored.read_text()), method  # the same keys and the same numbers
        assert res["all"]["num_images"] == SEQUENCES * FRAMES and res["dynamic"]["num_images"] >= 1
        assert res["lidar_fov"]["num_images"] == SEQUENCES * FRAMES and "lidar_fov_dynamic" in res
        assert f"| {method} | {res['all']['rmse_mm']:.1f} |" in printed


def test_a_rerun_has_nothing_to_render_so_no_compile_helper(demo_run, monkeypatch):
    from eventdc import demo

    out, argv, _ = demo_run
    assert scene_rendered(scene_folder(out, DEFAULT_SEED, FRAMES, SIZE, SEQUENCES), SEQUENCES)
    assert not scene_rendered(scene_folder(out, DEFAULT_SEED, FRAMES + 1, SIZE, SEQUENCES), SEQUENCES)  # another scene

    def no_helper(*args, **kwargs):
        raise AssertionError("a rerun started the compile helper")

    monkeypatch.setattr(demo.multiprocessing, "get_context", no_helper)
    before = (out / "metrics.json").read_text()
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(argv) == 0
    assert (out / "metrics.json").read_text() == before


def test_the_compile_helper_never_fails_or_prints(tmp_path, capsys):
    # A weights folder that is not one: the helper compiles the engine's kernels, then gives up quietly.
    (tmp_path / "weights").mkdir()
    (tmp_path / "weights" / "index.yaml").write_text("not: [an index")
    assert compile_ahead(DEFAULT_SEED, FRAMES, SIZE, tmp_path / "weights", True) is None
    assert capsys.readouterr() == ("", "")


def test_demo_prints_the_benchmark_regions_where_the_lidar_sees(demo_run):
    out, _, printed = demo_run
    results = json.loads((out / "metrics.json").read_text())
    table = printed[printed.index("where the LiDAR sees"):]
    assert "| method | lidar_fov RMSE (mm) | lidar_fov MAE (mm) | lidar_fov_dynamic RMSE (mm) | lidar_fov_dynamic MAE (mm) |" in table
    for method, res in results.items():
        cells = [f"{res[r][m]:.1f}" if r in res else "-" for r in ("lidar_fov", "lidar_fov_dynamic")
                 for m in ("rmse_mm", "mae_mm")]
        assert f"| {method} | " + " | ".join(cells) + " |" in table


def test_demo_per_scene_metrics_average_back_to_the_table(demo_run):
    """Per-image means: the scenes' RMSE, weighted by their image counts, is the whole table's."""
    out, _, printed = demo_run
    results = json.loads((out / "metrics.json").read_text())
    per_scene = json.loads((out / "metrics_per_scene.json").read_text())
    assert list(per_scene) == list(results)
    assert "per scene, on moving objects:" in printed
    for method, by_scene in per_scene.items():
        assert list(by_scene) == [f"seq_{k:05d}" for k in range(SEQUENCES)]
        for region in ("all", "dynamic", "lidar_fov"):
            scored = [m[region] for m in by_scene.values() if region in m]
            images = sum(r["num_images"] for r in scored)
            mean = sum(r["num_images"] * r["rmse_mm"] for r in scored) / images
            assert images == results[method][region]["num_images"]
            assert mean == pytest.approx(results[method][region]["rmse_mm"], rel=1e-9), (method, region)
        row = f"| {method} | " + " | ".join(f"{m['dynamic']['rmse_mm']:.1f}" if "dynamic" in m else "-"
                                            for m in by_scene.values()) + " |"
        assert row in printed


def test_demo_nearest_equals_an_independent_computation(demo_run):
    out, _, _ = demo_run
    results = json.loads((out / "metrics.json").read_text())
    (scene,) = out.glob("scene-*")
    acc = MetricAccumulator()
    assert sorted(p.name for p in scene.glob("seq_*")) == [f"seq_{k:05d}" for k in range(SEQUENCES)]
    for sample in EventDCDataset(scene, "test"):
        pred = quantize_depth(nearest_fill(sample["sparse"][0].numpy()))
        acc.add(pred, sample["gt"][0].numpy(), sample["motion"][0].numpy(), sample["sparse"][0].numpy())
    expected = acc.result()
    for region in ("all", "dynamic", "static", "lidar_fov", "lidar_fov_dynamic"):
        assert results["nearest"][region]["rmse_mm"] == pytest.approx(expected[region]["rmse_mm"], rel=1e-12)


def test_demo_panel_has_a_header_row_and_one_row_per_method(demo_run):
    out, _, _ = demo_run
    panel = cv2.imread(str(out / "panel.png"))
    W, H = SIZE
    label_bar = max(14, H // 12)  # eventdc.viz labels every tile with a bar on top
    rows = 1 + 2 + len(NON_LEARNED)
    assert panel.shape == (rows * (H + label_bar), 4 * W, 3)


def test_demo_without_shipped_weights_runs_the_classical_methods(demo_run, tmp_path, capsys):
    out, argv, _ = demo_run
    (scene,) = out.glob("scene-*")
    shutil.copytree(scene, tmp_path / "out" / scene.name)  # a complete scene is reused, not rendered again
    argv = list(argv)
    argv[argv.index("--out") + 1] = str(tmp_path / "out")
    argv[argv.index("--weights-dir") + 1] = str(tmp_path / "none")
    assert main(argv) == 0
    assert "no shipped EventDC weights found in" in capsys.readouterr().out
    assert list(json.loads((tmp_path / "out" / "metrics.json").read_text())) == list(NON_LEARNED)


def test_zoom_box_frames_the_largest_moving_object_at_the_tile_aspect():
    moving = np.zeros((128, 256), bool)
    moving[60:80, 100:130] = True  # 30 x 20 px object
    moving[10:12, 10:12] = True  # a speck
    x0, y0, x1, y1 = zoom_box(moving, aspect=2.0)
    assert (x1 - x0) == pytest.approx(2 * (y1 - y0), abs=1)
    assert x0 <= 100 and x1 >= 130 and y0 <= 60 and y1 >= 80
    assert 0 <= x0 and x1 <= 256 and 0 <= y0 and y1 <= 128
    assert zoom_box(np.zeros((128, 256), bool), 2.0) == (0, 0, 256, 128)


def test_nearest_fill_picks_a_nearest_point(rng):
    sparse = np.where(rng.random((15, 21)) < 0.05, rng.uniform(1, 50, (15, 21)), 0).astype(np.float32)
    ys, xs = np.nonzero(sparse)
    out = nearest_fill(sparse)
    for y in range(15):
        for x in range(21):
            d = np.hypot(ys - y, xs - x)
            chosen = d[sparse[ys, xs] == out[y, x]].min()
            assert chosen <= 1.05 * d.min() + 0.5  # chamfer metric: within a few percent of Euclidean


def test_toy_scene_lidar_lags_by_v_times_latency():
    cfg = ToySceneConfig()
    scene = ToyScene(cfg)
    t = 100_000
    sparse = scene.sparse(t)
    _, gt, mask = scene.render(t)
    rows = np.nonzero((sparse == cfg.box_depth_m).any(axis=1))[0]
    box_cols_lidar = np.nonzero(sparse[rows[0]] == cfg.box_depth_m)[0]
    box_cols_image = np.nonzero(gt[rows[0]] == cfg.box_depth_m)[0]
    shift = box_cols_image.min() - box_cols_lidar.min()
    expected = cfg.box_speed_px_s * cfg.lidar_latency_us * 1e-6
    assert abs(shift - expected) <= cfg.lidar_col_step
