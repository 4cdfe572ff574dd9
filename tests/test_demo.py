import json

import numpy as np

from eventdc.cli import main
from eventdc.models.baselines import nearest_fill
from eventdc.synth.toy import ToyScene, ToySceneConfig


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


def test_demo_runs_end_to_end(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path)]) == 0
    res = json.loads((tmp_path / "metrics.json").read_text())
    assert res["all"]["num_images"] == 6
    # Latency-shifted LiDAR hurts the moving box far more than the static wall.
    assert res["dynamic"]["mae_mm"] > 3 * res["static"]["mae_mm"]
    assert (tmp_path / "panel.png").stat().st_size > 1000
