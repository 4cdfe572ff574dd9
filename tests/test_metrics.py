import json

import numpy as np
import pytest

from eventdc.cli import main
from eventdc.io import read_depth, write_depth
from eventdc.metrics import METRIC_KEYS, MetricAccumulator, image_metrics


def devkit_reference(pred, gt):
    """The KITTI devkit formulas, written independently in plain NumPy (metres in, devkit units out)."""
    m = gt > 0
    p, g = np.maximum(pred[m].astype(np.float64), 1e-3), gt[m].astype(np.float64)
    r = np.maximum(p / g, g / p)
    return {
        "rmse_mm": 1000 * np.sqrt(((p - g) ** 2).mean()), "mae_mm": 1000 * np.abs(p - g).mean(),
        "irmse_per_km": 1000 * np.sqrt(((1 / p - 1 / g) ** 2).mean()), "imae_per_km": 1000 * np.abs(1 / p - 1 / g).mean(),
        "rel": (np.abs(p - g) / g).mean(), "delta_1_05": 100 * (r < 1.05).mean(), "delta_1_10": 100 * (r < 1.10).mean(),
        "delta_1_15": 100 * (r < 1.15).mean(), "delta_1_25": 100 * (r < 1.25).mean(),
    }


def random_pair(rng, h=20, w=30, density=0.5):
    gt = rng.uniform(1, 80, (h, w)) * (rng.random((h, w)) < density)
    pred = gt * rng.uniform(0.8, 1.2, (h, w)) + rng.normal(0, 0.5, (h, w))
    pred[0, 0] = -1.0  # a negative prediction must be clamped, not crash the inverse metrics
    gt[0, 0] = 10.0
    return pred, gt


def test_metrics_equal_independent_devkit(rng):
    for _ in range(10):
        pred, gt = random_pair(rng)
        ours, ref = image_metrics(pred, gt), devkit_reference(pred, gt)
        for k in METRIC_KEYS:
            assert ours[k] == pytest.approx(ref[k], rel=1e-9, abs=1e-9), k


def test_per_image_average_differs_from_pooled_and_ignores_batching(rng):
    # Two images with very different valid-pixel counts: the devkit averages per image.
    a_pred, a_gt = random_pair(rng, density=0.9)
    b_pred, b_gt = random_pair(rng, density=0.05)
    b_pred = b_gt + 20.0 * (b_gt > 0)
    acc = MetricAccumulator(depth_bins=())
    acc.add_batch(np.stack([a_pred, b_pred]), np.stack([a_gt, b_gt]))
    per_image = acc.result()["all"]["rmse_mm"]
    expected = (devkit_reference(a_pred, a_gt)["rmse_mm"] + devkit_reference(b_pred, b_gt)["rmse_mm"]) / 2
    pooled = devkit_reference(np.concatenate([a_pred, b_pred]), np.concatenate([a_gt, b_gt]))["rmse_mm"]
    assert per_image == pytest.approx(expected)
    assert per_image > 1.5 * pooled  # the two protocols really differ here
    single = MetricAccumulator(depth_bins=())
    single.add(b_pred, b_gt)
    single.add(a_pred, a_gt)  # batch size 1, other order: same result
    assert single.result()["all"]["rmse_mm"] == pytest.approx(per_image)


def test_regions_and_range():
    gt = np.array([[5.0, 15.0], [30.0, 0.0]])
    pred = np.array([[6.0, 15.0], [30.0, 9.0]])
    motion = np.array([[1, 0], [0, 1]])
    acc = MetricAccumulator(depth_bins=((0, 10), (10, 50)))
    acc.add(pred, gt, motion)
    res = acc.result()
    assert res["dynamic"]["mae_mm"] == pytest.approx(1000.0)  # only the 5 m pixel is valid and moving
    assert res["static"]["mae_mm"] == pytest.approx(0.0)
    assert res["depth_0_10m"]["mae_mm"] == pytest.approx(1000.0)
    assert image_metrics(pred, gt, max_depth=10.0)["mae_mm"] == pytest.approx(1000.0)
    assert image_metrics(pred, np.zeros_like(gt)) is None


def test_depth_png_roundtrip_is_exact_to_1_256(tmp_path, rng):
    depth = rng.uniform(0.5, 200.0, (16, 24)).astype(np.float32)
    depth[0, :5] = 0
    write_depth(tmp_path / "d.png", depth)
    back = read_depth(tmp_path / "d.png")
    assert np.all(back[0, :5] == 0)
    assert np.abs(back - depth).max() <= 0.5 / 256 + 1e-6
    quantised = np.round(depth * 256) / 256
    write_depth(tmp_path / "q.png", quantised)
    assert np.array_equal(read_depth(tmp_path / "q.png"), quantised.astype(np.float32))


def _write_pairs(root, rng, n=3, shape=(12, 16)):
    for i in range(n):
        gt = rng.uniform(1, 50, shape) * (rng.random(shape) < 0.6)
        write_depth(root / "gt" / "seq" / f"{i:06d}.png", gt)
        write_depth(root / "pred" / "seq" / f"{i:06d}.png", gt * 1.02 + 0.1)


def test_metrics_cli_writes_json_with_the_documented_keys(tmp_path, rng, capsys):
    _write_pairs(tmp_path, rng)
    assert main(["metrics", "--pred", str(tmp_path / "pred"), "--gt", str(tmp_path / "gt"),
                 "--json", str(tmp_path / "m.json")]) == 0
    assert "| all | 3 |" in capsys.readouterr().out
    res = json.loads((tmp_path / "m.json").read_text())
    assert set(METRIC_KEYS) <= set(res["all"])
    assert 100 < res["all"]["mae_mm"] < 1500


def _one_line_error(capsys, argv, *needles):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: ")
    for needle in needles:
        assert needle in err, err


def test_metrics_cli_bad_inputs(tmp_path, rng, capsys):
    import cv2

    _write_pairs(tmp_path, rng)
    args = ["metrics", "--pred", str(tmp_path / "pred"), "--gt", str(tmp_path / "gt")]
    bad8 = tmp_path / "pred" / "seq" / "000000.png"
    cv2.imwrite(str(bad8), np.zeros((12, 16), np.uint8))
    _one_line_error(capsys, args, str(bad8), "16-bit")
    write_depth(bad8, np.ones((10, 16)))
    _one_line_error(capsys, args, str(bad8), "16x10", "16x12")
    bad8.unlink()
    _one_line_error(capsys, args, str(bad8), "no prediction")
