"""MVSEC HDF5 files (tiny, published layout): the mvsec loader."""

import h5py
import numpy as np
import pytest
import yaml

from eventdc.datasets import build_dataset
from eventdc.errors import EventDCError

W, H = 48, 36
FX, CX, CY = 40.0, 23.5, 17.5
T_LIDAR = [[0, -1, 0, 0.02], [0, 0, -1, 0.05], [1, 0, 0, 0], [0, 0, 0, 1]]  # velodyne -> cam0
EV_T = 10.0  # s


def write_mvsec(root, rng=None):
    rng = rng or np.random.default_rng(2)
    calib = root / "indoor_flying_calib"
    calib.mkdir(parents=True)
    cam = {"camera_model": "pinhole", "intrinsics": [FX, FX, CX, CY], "distortion_model": "equidistant",
           "distortion_coeffs": [0.0, 0.0, 0.0, 0.0], "resolution": [W, H],
           "rectification_matrix": np.eye(3).tolist(),
           "projection_matrix": [[FX, 0, CX, 0], [0, FX, CY, 0], [0, 0, 1, 0]], "rostopic": "/davis/left/image_raw"}
    (calib / "camchain-imucam-indoor_flying.yaml").write_text(yaml.safe_dump({"cam0": cam, "T_cam0_lidar": T_LIDAR}))
    n = 3000
    t = np.sort(rng.uniform(EV_T, EV_T + 0.3, n))
    ev = np.column_stack([rng.integers(0, W, n), rng.integers(0, H, n), t, rng.choice([-1.0, 1.0], n)])
    scans = np.zeros((3, 6, 4), np.float32)  # padded with zero rows
    scans[:, :3, :3] = [[5.0, 0.5, -0.2], [8.0, -1.0, 0.3], [4.0, 0.52, -0.21]]
    with h5py.File(root / "indoor_flying1_data.hdf5", "w") as f:
        f["davis/left/events"] = ev
        f["davis/left/image_raw"] = np.full((4, H, W), 90, np.uint8)
        f["davis/left/image_raw_ts"] = EV_T + np.array([0.0, 0.1, 0.2, 0.3])
        f["velodyne/scans"] = scans
        f["velodyne/scans_ts"] = EV_T + np.array([0.05, 0.1, 0.15])
    depth = np.full((2, H, W), np.nan, np.float32)
    depth[:, 10:20, 10:30] = 4.25
    with h5py.File(root / "indoor_flying1_gt.hdf5", "w") as f:
        f["davis/left/depth_image_rect"] = depth
        f["davis/left/depth_image_rect_ts"] = EV_T + np.array([0.1, 0.2])
    return ev


def undistort_equidistant_k0(u, v):
    """Closed form for k1..k4 = 0: the distorted radius is the angle theta, the pinhole one tan(theta)."""
    xd, yd = (u - CX) / FX, (v - CY) / FX
    th = np.hypot(xd, yd)
    s = np.where(th > 0, np.tan(th) / np.where(th > 0, th, 1), 1.0)
    return FX * xd * s + CX, FX * yd * s + CY


def test_mvsec_loader(tmp_path):
    rows = write_mvsec(tmp_path)
    ds = build_dataset("mvsec", root=tmp_path, sequences="indoor_flying1", occlusion_window=0)
    assert len(ds) == 2
    s = ds.raw(0)
    t_us = int(round((EV_T + 0.1) * 1e6))
    assert s["timestamp_us"] == t_us
    assert s["gt"][15, 15] == 4.25 and s["gt"][0, 0] == 0 and np.isfinite(s["gt"]).all()
    # Velodyne -> cam0 -> P: the scan at 10.1 s; zero padding rows are not points.
    for X, Y, Z in [(5.0, 0.5, -0.2), (8.0, -1.0, 0.3)]:
        xc, yc, zc = -Y + 0.02, -Z + 0.05, X
        u, v = int(np.floor(FX * xc / zc + CX + 0.5)), int(np.floor(FX * yc / zc + CY + 0.5))
        assert s["sparse"][v, u] == pytest.approx(zc, abs=1e-6)
    assert np.count_nonzero(s["sparse"]) == 3
    # Events of the window, rectified through the equidistant model.
    t_ev = np.round(rows[:, 2] * 1e6)
    sel = (t_ev >= t_us - 15000) & (t_ev < t_us + 15000)
    ur, vr = undistort_equidistant_k0(rows[sel, 0], rows[sel, 1])
    ui, vi = np.floor(ur + 0.5).astype(int), np.floor(vr + 0.5).astype(int)
    inside = (ui >= 0) & (ui < W) & (vi >= 0) & (vi < H)
    ev = s["events"]
    assert len(ev) == int(inside.sum()) > 0
    assert sorted(zip(ev.x.tolist(), ev.y.tolist())) == sorted(zip(ui[inside].tolist(), vi[inside].tolist()))
    assert s["rgb"].shape == (H, W, 3) and s["rgb"][H // 2, W // 2, 0] == 90
    item = ds[1]
    assert item["valid"].sum() == 200 and item["events"].shape == (5, H, W)


def test_mvsec_missing_calibration_and_datasets(tmp_path):
    write_mvsec(tmp_path)
    with pytest.raises(EventDCError, match="file not found"):
        build_dataset("mvsec", root=tmp_path, sequences="outdoor_day1")
    with h5py.File(tmp_path / "indoor_flying1_gt.hdf5", "a") as f:
        del f["davis/left/depth_image_rect_ts"]
    with pytest.raises(EventDCError, match="depth_image_rect_ts") as info:
        build_dataset("mvsec", root=tmp_path, sequences=["indoor_flying1"])
    assert "indoor_flying1_gt.hdf5" in str(info.value)


def test_split_names_the_sequences(tmp_path):
    write_mvsec(tmp_path)
    assert len(build_dataset("mvsec", root=tmp_path, split="indoor_flying1")) == 2
    with pytest.raises(EventDCError, match="no MVSEC sequences"):
        build_dataset("mvsec", root=tmp_path)
