"""DSEC in its published layout (tiny): the dsec loader and ``eventdc build dsec``."""

import cv2
import h5py
import hdf5plugin
import numpy as np
import pytest
import yaml

from eventdc.datasets import EventDCLayout, build_dataset
from eventdc.datasets.builders.dsec import build_dsec
from eventdc.datasets.dsec import disparity_to_depth, read_cam_to_cam
from eventdc.errors import EventDCError
from eventdc.events.stream import ms_to_idx

T0 = 50_000_000_000  # us, like DSEC's absolute clock
F0, CX0, CY0 = 300.0, 319.5, 239.5  # camRect0 (event), 640x480
F1, CX1, CY1 = 150.0, 99.5, 74.5  # camRect1 (image), 200x150 here (1440x1080 in DSEC)
BASELINE = 0.6
IMAGE_US = [0, 50_000, 100_000, 150_000]
GT_US = [0, 100_000]


def write_dsec(root, seq="zurich_city_00_a", rng=None):
    rng = rng or np.random.default_rng(3)
    d = root / "train" / seq
    (d / "calibration").mkdir(parents=True)
    Q = [[1, 0, 0, -CX0], [0, 1, 0, -CY0], [0, 0, 0, F0], [0, 0, 1 / BASELINE, 0]]
    Q1 = [[1, 0, 0, -CX1], [0, 1, 0, -CY1], [0, 0, 0, F1], [0, 0, 1 / BASELINE, 0]]
    calib = {"intrinsics": {"camRect0": {"camera_matrix": [F0, F0, CX0, CY0], "resolution": [640, 480]},
                            "camRect1": {"camera_matrix": [F1, F1, CX1, CY1], "resolution": [200, 150]}},
             "extrinsics": {"R_rect0": np.eye(3).tolist(), "R_rect1": np.eye(3).tolist(),
                            "T_10": [[1, 0, 0, -0.1], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]},
             "disparity_to_depth": {"cams_03": Q, "cams_12": Q1}}
    (d / "calibration" / "cam_to_cam.yaml").write_text(yaml.safe_dump(calib))
    # Events: the original file has no width/height attributes (640x480 is implied).
    n = 4000
    t = np.sort(rng.integers(0, 200_000, n)).astype(np.uint32)
    x, y = rng.integers(0, 640, n).astype(np.uint16), rng.integers(0, 480, n).astype(np.uint16)
    p = rng.integers(0, 2, n).astype(np.uint8)
    (d / "events" / "left").mkdir(parents=True)
    with h5py.File(d / "events" / "left" / "events.h5", "w") as f:
        for name, arr in (("x", x), ("y", y), ("t", t), ("p", p)):
            f.create_dataset(f"events/{name}", data=arr, **hdf5plugin.Blosc(cname="zstd"))
        f.create_dataset("ms_to_idx", data=ms_to_idx(t.astype(np.int64)))
        f.create_dataset("t_offset", data=np.int64(T0))
    xs, ys = np.meshgrid(np.arange(640, dtype=np.float32), np.arange(480, dtype=np.float32))
    with h5py.File(d / "events" / "left" / "rectify_map.h5", "w") as f:
        f["rectify_map"] = np.stack([xs + 2.4, ys - 1.3], axis=-1)
    (d / "images" / "left" / "rectified").mkdir(parents=True)
    ramp = np.tile((np.arange(200) + 20).astype(np.uint8), (150, 1))
    for i in range(len(IMAGE_US)):
        cv2.imwrite(str(d / "images" / "left" / "rectified" / f"{i:06d}.png"), np.stack([ramp * 0 + 9, ramp, ramp], -1))
    (d / "images" / "timestamps.txt").write_text("".join(f"{T0 + t}\n" for t in IMAGE_US))
    (d / "disparity" / "event").mkdir(parents=True)
    for k, t_us in enumerate(GT_US):
        disp = np.zeros((480, 640), np.uint16)
        disp[100:300, 200:400] = 3200 + 256 * k  # 12.5 px (and 13.5)
        cv2.imwrite(str(d / "disparity" / "event" / f"{2 * k:06d}.png"), disp)
    (d / "disparity" / "timestamps.txt").write_text("".join(f"{T0 + t}\n" for t in GT_US))
    return np.column_stack([x, y, t.astype(np.int64) + T0])


def test_disparity_to_depth_with_q_is_exact():
    Q = np.array([[1, 0, 0, -CX0], [0, 1, 0, -CY0], [0, 0, 0, F0], [0, 0, 1 / BASELINE, 0]])
    disp = np.array([[0.0, 12.5], [25.0, -1.0]])
    np.testing.assert_allclose(disparity_to_depth(disp, Q), [[0, F0 * BASELINE / 12.5], [F0 * BASELINE / 25, 0]],
                               rtol=1e-6)


def test_dsec_loader(tmp_path):
    written = write_dsec(tmp_path)
    ds = build_dataset("dsec", root=tmp_path, split="train", sparse="random:500")
    assert len(ds) == 2
    s = ds.raw(1)
    assert s["timestamp_us"] == T0 + 100_000 and s["gt"].shape == (480, 640)
    assert s["gt"][150, 250] == pytest.approx(F0 * BASELINE / 13.5, rel=1e-6) and s["gt"][0, 0] == 0
    assert np.count_nonzero(s["sparse"]) == 500 and np.all(s["sparse"][s["sparse"] > 0] == s["gt"][s["sparse"] > 0])
    np.testing.assert_allclose(s["K"], [[F0, 0, CX0], [0, F0, CY0], [0, 0, 1]])
    # Events: the +-15 ms window, moved by the rectify map (+2.4, -1.3 -> +2, -1 after rounding).
    t = T0 + 100_000
    sel = (written[:, 2] >= t - 15000) & (written[:, 2] < t + 15000)
    moved = written[sel] + [2, -1, 0]
    inside = (moved[:, 0] < 640) & (moved[:, 1] >= 0)
    ev = s["events"]
    assert len(ev) == int(inside.sum()) > 0
    assert sorted(zip(ev.x.tolist(), ev.y.tolist(), ev.t.tolist())) == sorted(map(tuple, moved[inside].tolist()))
    # RGB: camRect1 moved into camRect0 (identity rotations): x1 = (u - cx0) * f1 / f0 + cx1.
    u = np.arange(200, 440)
    x1 = (u - CX0) * F1 / F0 + CX1
    np.testing.assert_allclose(s["rgb"][240, 200:440, 1], x1 + 20, atol=1.0)
    assert ds[0]["events"].shape == (5, 480, 640)
    with pytest.raises(EventDCError, match="sparse mode"):
        build_dataset("dsec", root=tmp_path, sparse="some")


def test_build_dsec_matches_the_loader_and_resumes(tmp_path):
    write_dsec(tmp_path)
    stats = build_dsec(tmp_path, tmp_path / "out", sparse="random:300")
    assert stats["written"] == 2
    layout = EventDCLayout(tmp_path / "out")
    ds = build_dataset("dsec", root=tmp_path, sparse="random:300")
    for ref, i in zip(layout.split("train"), range(2), strict=True):
        a, b = layout.read_sample(ref), ds.raw(i)
        np.testing.assert_allclose(a["gt"], b["gt"], atol=1 / 512)
        np.testing.assert_allclose(a["sparse"], b["sparse"], atol=1 / 512)
        np.testing.assert_array_equal(a["rgb"], b["rgb"])
        assert a["events"] == b["events"]
    assert build_dsec(tmp_path, tmp_path / "out", sparse="random:300")["written"] == 0


def test_bad_calibration_is_named(tmp_path):
    write_dsec(tmp_path)
    path = tmp_path / "train" / "zurich_city_00_a" / "calibration" / "cam_to_cam.yaml"
    data = yaml.safe_load(path.read_text())
    data["disparity_to_depth"]["cams_03"] = [[1, 0], [0, 1]]
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(EventDCError, match="cams_03 must be 4x4") as info:
        read_cam_to_cam(path)
    assert "cam_to_cam.yaml" in str(info.value)


def test_split_names_sequences(tmp_path):
    write_dsec(tmp_path)
    write_dsec(tmp_path, seq="thun_00_a")
    assert len(build_dataset("dsec", root=tmp_path, split="train")) == 4
    ds = build_dataset("dsec", root=tmp_path, split="train:thun_00_a")
    assert len(ds) == 2 and ds.raw(0)["sequence"] == "thun_00_a"
    with pytest.raises(EventDCError, match="none of the sequences"):
        build_dataset("dsec", root=tmp_path, split="train:nowhere")


def test_cli_build_dsec(tmp_path, capsys):
    from eventdc.cli import main

    write_dsec(tmp_path / "dsec")
    root = str(tmp_path / "dsec")
    assert main(["build", "dsec", "--root", root, "--out", str(tmp_path / "dsec" / "o")]) == 2  # inside its input
    assert "--out lies inside the folder of --root" in capsys.readouterr().err
    assert main(["build", "dsec", "--root", root, "--out", str(tmp_path / "o"), "--out-split", "test"]) == 0
    assert "2 samples in 1 sequences" in capsys.readouterr().out
    assert len(EventDCLayout(tmp_path / "o").split("test")) == 2
    assert main(["build", "dsec", "--root", str(tmp_path / "nowhere"), "--out", str(tmp_path / "o2")]) == 2
    assert "DSEC folder not found" in capsys.readouterr().err
