import json

import numpy as np
import pytest

from eventdc.cli import main
from eventdc.errors import EventDCError
from eventdc.io import read_depth, write_depth
from eventdc.metrics import METRIC_KEYS, MetricAccumulator, image_metrics, markdown_table


def devkit_reference(pred, gt):
    """The KITTI devkit formulas, written independently in plain NumPy (metres in, devkit units out)."""
    m = gt > 0
    p, g = np.maximum(pred[m].astype(np.float64), 1e-3), gt[m].astype(np.float64)
    r = np.maximum(p / g, g / p)
    d = np.log(p) - np.log(g)
    return {
        "sq_rel": (((g - p) / g) ** 2).mean(), "silog": np.sqrt((d ** 2).mean() - d.mean() ** 2),
        "log_mae": np.abs(d).mean(), "log_rmse": np.sqrt((d ** 2).mean()),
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


def test_lidar_fov_is_the_valid_gt_at_and_below_the_highest_sparse_row():
    gt = np.array([[0, 0], [20, 20], [10, 10], [10, 0], [10, 10]], float)
    pred = np.array([[1, 1], [30, 30], [11, 10], [12, 7], [10, 13]], float)
    sparse = np.zeros_like(gt)
    sparse[2, 1], sparse[4, 0] = 9.0, 10.0  # highest point: row 2
    motion = np.zeros_like(gt)
    motion[1, 0] = motion[3, 0] = 1
    acc = MetricAccumulator(depth_bins=())
    per_image = acc.add(pred, gt, motion, sparse)
    # rows 2-4, valid GT: errors 1, 0, 2, 0, 3 m; row 1 (20 m GT, 10 m errors) is above the LiDAR
    assert per_image["lidar_fov"]["mae_mm"] == pytest.approx(1000 * 6 / 5)
    assert per_image["lidar_fov"]["rmse_mm"] == pytest.approx(1000 * np.sqrt(14 / 5))
    assert per_image["all"]["mae_mm"] == pytest.approx(1000 * 26 / 7)
    assert per_image["lidar_fov_dynamic"]["mae_mm"] == pytest.approx(2000.0)  # only (3, 0)
    assert per_image["dynamic"]["mae_mm"] == pytest.approx(6000.0)  # (1, 0) and (3, 0)
    assert set(per_image["lidar_fov"]) == set(METRIC_KEYS)
    # An image without any sparse point counts in no lidar_fov region; one without a sparse map neither.
    acc.add(pred + 1.0, gt, motion, np.zeros_like(gt))
    acc.add(pred + 1.0, gt, motion)
    res = acc.result()
    assert list(res) == ["all", "dynamic", "static", "lidar_fov", "lidar_fov_dynamic"]
    assert res["all"]["num_images"] == 3
    assert res["lidar_fov"]["num_images"] == res["lidar_fov_dynamic"]["num_images"] == 1
    assert res["lidar_fov"]["mae_mm"] == pytest.approx(1200.0)


def test_lidar_fov_through_add_batch_and_without_motion(rng):
    import torch

    pred, gt = random_pair(rng, h=8, w=6, density=1.0)
    sparse = np.zeros((2, 1, 8, 6), np.float32)
    sparse[0, 0, 5, 3] = 7.0
    sparse[1, 0, 1, 0] = np.nan  # not a point
    sparse[1, 0, 2, 2] = 3.0
    acc = MetricAccumulator(depth_bins=())
    acc.add_batch(torch.tensor(np.stack([pred, pred]))[:, None], np.stack([gt, gt])[:, None],
                  sparse=torch.from_numpy(sparse))
    res = acc.result()
    expected = (image_metrics(pred[5:], gt[5:])["rmse_mm"] + image_metrics(pred[2:], gt[2:])["rmse_mm"]) / 2
    assert res["lidar_fov"]["rmse_mm"] == pytest.approx(expected)
    assert res["lidar_fov"]["num_images"] == 2 and "lidar_fov_dynamic" not in res


def test_empty_selections_are_refused():
    for lo, hi in ((100.0, 1.0), (float("nan"), None), (None, float("inf")), (-1.0, None), (None, 0.0)):
        with pytest.raises(EventDCError, match="empty selection"):
            MetricAccumulator(min_depth=lo, max_depth=hi)
    acc = MetricAccumulator(min_depth=90.0)
    acc.add(np.ones((2, 2)), np.full((2, 2), 50.0))
    with pytest.raises(EventDCError, match=r"no valid GT pixel \(gt > 0 in \[90, inf\] m\)"):
        acc.require_result()


def test_tables_show_every_metric_and_tolerate_old_results(rng):
    pred, gt = random_pair(rng)
    acc = MetricAccumulator(depth_bins=())
    acc.add(pred, gt)
    res = acc.result()
    table = markdown_table(res)
    assert "| region | images | RMSE (mm) |" in table and "| region | images | sqREL | SILog | log MAE | log RMSE |" in table
    assert f"| all | 1 | {res['all']['sq_rel']:.4f} | {res['all']['silog']:.4f} |" in table
    del res["all"]["silog"]  # JSON written before the metric existed
    assert "| all | 1 | " in markdown_table(res) and " - |" in markdown_table(res)


def test_metrics_cli_sparse_gives_lidar_fov(tmp_path, rng):
    _write_pairs(tmp_path, rng, n=2)
    for i, row in enumerate((3, 0)):
        sparse = np.zeros((12, 16))
        sparse[row, 5], sparse[10, 2] = 4.0, 8.0
        write_depth(tmp_path / "sparse" / "seq" / f"{i:06d}.png", sparse)
    write_depth(tmp_path / "sparse" / "other" / "000000.png", np.ones((3, 3)))  # no GT: ignored
    assert main(["metrics", "--pred", str(tmp_path / "pred"), "--gt", str(tmp_path / "gt"),
                 "--sparse", str(tmp_path / "sparse"), "--json", str(tmp_path / "m.json")]) == 0
    res = json.loads((tmp_path / "m.json").read_text())
    images = [(read_depth(tmp_path / "pred" / "seq" / f"{i:06d}.png"), read_depth(tmp_path / "gt" / "seq" / f"{i:06d}.png"))
              for i in range(2)]
    expected = (image_metrics(images[0][0][3:], images[0][1][3:])["mae_mm"]
                + image_metrics(*images[1])["mae_mm"]) / 2
    assert res["lidar_fov"]["mae_mm"] == pytest.approx(expected, rel=1e-12)
    assert res["lidar_fov"]["num_images"] == 2 and set(res["lidar_fov"]) == set(res["all"])


def test_metrics_cli_sparse_bad_inputs(tmp_path, rng, capsys):
    _write_pairs(tmp_path, rng, n=2)
    args = ["metrics", "--pred", str(tmp_path / "pred"), "--gt", str(tmp_path / "gt"), "--sparse", str(tmp_path / "sparse")]
    _one_line_error(capsys, args, str(tmp_path / "sparse"), "folder not found")
    write_depth(tmp_path / "sparse" / "seq" / "000000.png", np.ones((12, 16)))
    _one_line_error(capsys, args, str(tmp_path / "sparse" / "seq" / "000001.png"), "no sparse depth for GT")
    write_depth(tmp_path / "sparse" / "seq" / "000001.png", np.ones((12, 15)))
    _one_line_error(capsys, args, "sparse depth is 15x12", "16x12")


def test_metrics_cli_refuses_empty_selections(tmp_path, rng, capsys):
    _write_pairs(tmp_path, rng)  # GT in 1-50 m
    args = ["metrics", "--pred", str(tmp_path / "pred"), "--gt", str(tmp_path / "gt")]
    _one_line_error(capsys, args + ["--min-depth", "100", "--max-depth", "1"], "empty selection", "above max depth")
    _one_line_error(capsys, args + ["--min-depth", "nan"], "--min-depth", "finite", "nan")  # refused when parsed
    _one_line_error(capsys, args + ["--min-depth", "60"], str(tmp_path / "gt"), "empty selection: no valid GT pixel")
    assert main(args + ["--min-depth", "10", "--max-depth", "20"]) == 0  # a real selection still scores
