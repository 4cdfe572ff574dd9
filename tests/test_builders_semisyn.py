"""KITTI (raw + depth completion) in miniature: the kitti-dc loader and ``eventdc build semisyn``."""

import cv2
import numpy as np
import pytest

from conftest import shared_file
from eventdc.datasets import EventDCLayout, build_dataset
from eventdc.datasets.builders.common import linear_to_srgb, srgb_to_linear
from eventdc.datasets.builders.semisyn import build_semisyn, window_events
from eventdc.datasets.kitti import kitti_camera, parse_kitti_time, read_velodyne_bin
from eventdc.errors import EventDCError
from eventdc.io import read_depth, write_depth
from eventdc.synth.blur import radial_blur

DRIVE = "2011_09_26_drive_0001_sync"
W, H = 80, 40
K = np.array([[60.0, 0, 39.5], [0, 60.0, 19.5], [0, 0, 1]])
STAMP0 = "2011-09-26 13:02:25.964389445"
T0_US = 1317042145964389  # STAMP0 in us since the epoch (UTC)


def texture(shift):
    rng = np.random.default_rng(5)
    base = cv2.GaussianBlur(rng.random((H, W + 64)).astype(np.float32), (0, 0), 2.0)
    base = (base - base.min()) / (base.max() - base.min())
    img = (40 + 180 * base[:, shift:shift + W]).astype(np.uint8)
    return np.stack([img, img, img], axis=-1)


def write_kitti(root):
    """KITTI raw (7 frames, 10 Hz) and DC train (frames 2..4) in the official layout."""
    raw, dc = root / "raw", root / "dc"
    date = raw / "2011_09_26"
    drive = date / DRIVE
    P2 = K @ np.hstack([np.eye(3), [[0.06], [0.0], [0.0]]])
    R_rect = np.eye(3)
    (date).mkdir(parents=True)
    (date / "calib_cam_to_cam.txt").write_text(
        "calib_time: 09-Jan-2012 13:57:47\ncorner_dist: 9.950000e-02\n"
        f"R_rect_00: {' '.join(map(str, R_rect.ravel()))}\n"
        f"P_rect_02: {' '.join(map(str, P2.ravel()))}\nS_rect_02: {W} {H}\n")
    Rv = np.array([[0, -1, 0], [0, 0, -1], [1, 0, 0]], float)
    (date / "calib_velo_to_cam.txt").write_text(
        f"calib_time: 15-Mar-2012 11:37:16\nR: {' '.join(map(str, Rv.ravel()))}\nT: 0.0 -0.08 -0.27\n")
    (drive / "image_02" / "data").mkdir(parents=True)
    stamps = []
    for f in range(7):
        cv2.imwrite(str(drive / "image_02" / "data" / f"{f:010d}.png"), texture(3 * f)[..., ::-1])
        us = 964389 + 100_000 * f
        stamps.append(f"2011-09-26 13:02:{25 + us // 1_000_000:02d}.{us % 1_000_000:06d}445")
    (drive / "image_02" / "timestamps.txt").write_text("\n".join(stamps) + "\n")
    (drive / "velodyne_points" / "data").mkdir(parents=True)
    np.array([[10, 1, -0.5, 0.3], [20, -2, 0.2, 0.9]], np.float32).tofile(
        drive / "velodyne_points" / "data" / "0000000002.bin")
    for f in (2, 3, 4):
        gt = np.zeros((H, W), np.float32)
        gt[20:, :] = 10.0 + f + np.arange(W) / 256.0
        sparse = np.zeros((H, W), np.float32)
        sparse[20::4, ::3] = gt[20::4, ::3]
        for kind, img in (("groundtruth", gt), ("velodyne_raw", sparse)):
            write_depth(dc / "train" / DRIVE / "proj_depth" / kind / "image_02" / f"{f:010d}.png", img)
    return raw, dc


def test_kitti_calibration_matches_the_devkit_formula(tmp_path):
    raw, _ = write_kitti(tmp_path)
    Kc, T = kitti_camera(raw / "2011_09_26", "image_02")
    np.testing.assert_allclose(Kc, K)
    X = np.array([10.0, 1.0, -0.5, 1.0])
    c2c = dict(line.split(":", 1) for line in (raw / "2011_09_26" / "calib_cam_to_cam.txt").read_text().splitlines())
    P2 = np.array(c2c["P_rect_02"].split(), float).reshape(3, 4)
    Tv = np.eye(4)
    Tv[:3, :3] = [[0, -1, 0], [0, 0, -1], [1, 0, 0]]
    Tv[:3, 3] = [0, -0.08, -0.27]
    devkit = P2 @ Tv @ X  # R_rect_00 is the identity here
    ours = Kc @ (T @ X)[:3]
    np.testing.assert_allclose(ours[:2] / ours[2], devkit[:2] / devkit[2])
    assert parse_kitti_time(STAMP0) == T0_US
    pts = read_velodyne_bin(raw / "2011_09_26" / DRIVE / "velodyne_points" / "data" / "0000000002.bin")
    assert pts.shape == (2, 4) and pts[1, 0] == 20
    bad = tmp_path / "bad.bin"
    bad.write_bytes(bytes(10))
    with pytest.raises(EventDCError, match="16-byte points"):
        read_velodyne_bin(bad)


def test_kitti_dc_loader(tmp_path):
    raw, dc = write_kitti(tmp_path)
    ds = build_dataset("kitti-dc", root=dc, split="train", raw_root=raw, cameras=("image_02",))
    assert len(ds) == 3
    raw_sample = ds.raw(1)
    assert raw_sample["index"] == 3 and raw_sample["timestamp_us"] == T0_US + 300_000
    np.testing.assert_array_equal(raw_sample["gt"],
                                  read_depth(dc / "train" / DRIVE / "proj_depth" / "groundtruth" / "image_02" / "0000000003.png"))
    np.testing.assert_array_equal(raw_sample["rgb"], texture(9))
    item = ds[1]
    assert item["rgb"].shape == (3, H, W) and float(item["events"].abs().sum()) == 0.0
    cropped = build_dataset("kitti-dc", root=dc, split="train", raw_root=raw, cameras=("image_02",), crop=(16, 64))
    s = cropped.raw(0)
    assert s["gt"].shape == (16, 64)
    np.testing.assert_allclose(s["K"][:2, 2], [39.5 - 8, 19.5 - 24])
    np.testing.assert_array_equal(s["gt"], ds.raw(0)["gt"][24:, 8:72])
    with pytest.raises(EventDCError, match="raw_root"):
        build_dataset("kitti-dc", root=dc, split="train")


def test_kitti_val_selection(tmp_path):
    sel = tmp_path / "dc" / "depth_selection" / "val_selection_cropped"
    name = f"{DRIVE}_image_0000000005_image_02"
    for sub in ("image", "velodyne_raw", "groundtruth_depth", "intrinsics"):
        (sel / sub).mkdir(parents=True)
    cv2.imwrite(str(sel / "image" / f"{name}.png"), texture(0))
    gt = np.full((H, W), 7.5, np.float32)
    write_depth(sel / "groundtruth_depth" / f"{DRIVE}_groundtruth_depth_0000000005_image_02.png", gt)
    write_depth(sel / "velodyne_raw" / f"{DRIVE}_velodyne_raw_0000000005_image_02.png", gt * (np.arange(W) % 5 == 0))
    (sel / "intrinsics" / f"{name}.txt").write_text(" ".join(map(str, K.ravel())))
    ds = build_dataset("kitti-dc", root=tmp_path / "dc", split="val_selection")
    s = ds.raw(0)
    np.testing.assert_allclose(s["K"], K)
    assert s["gt"][0, 0] == 7.5 and np.count_nonzero(s["sparse"]) == H * 16


def test_build_semisyn(tmp_path):
    raw, dc = write_kitti(tmp_path)
    out = tmp_path / "semisyn"
    stats = build_semisyn(raw, dc, out, blur_strength=0.05, blur_steps=4, crop=(32, 64), max_px=1.0)
    assert stats == {"samples": 3, "written": 3, "sequences": 1}
    layout = EventDCLayout(out)
    assert layout.size == (64, 32) and layout.meta["generator"][f"{DRIVE}_02"]["blur_steps"] == 4
    refs = layout.split("train")
    assert [r.index for r in refs] == [2, 3, 4]
    s = layout.read_sample(refs[1])
    assert s["timestamp_us"] == T0_US + 300_000
    np.testing.assert_allclose(s["K"], [[60, 0, 39.5 - 8], [0, 60, 19.5 - 8], [0, 0, 1]])
    blurred = linear_to_srgb(radial_blur(srgb_to_linear(texture(9)), 0.05, 4))
    np.testing.assert_array_equal(s["rgb"], blurred[8:, 8:72])
    gt_full = read_depth(dc / "train" / DRIVE / "proj_depth" / "groundtruth" / "image_02" / "0000000003.png")
    np.testing.assert_array_equal(s["gt"], gt_full[8:, 8:72])
    ev = s["events"]
    assert len(ev) > 50 and ev.t.min() >= s["timestamp_us"] - 15000 and ev.t.max() < s["timestamp_us"] + 15000
    assert (ev.p > 0).any() and (ev.p < 0).any()
    # Windows of the three samples do not overlap; events.h5 holds exactly their union.
    total = sum(len(layout.read_sample(r)["events"]) for r in refs)
    with layout.events_file(refs[0].sequence) as f:
        assert len(f) == total
    assert build_semisyn(raw, dc, out, blur_strength=0.05, blur_steps=4, crop=(32, 64))["written"] == 0
    with pytest.raises(EventDCError, match="other parameters"):
        build_semisyn(raw, dc, out, blur_strength=0.1, blur_steps=4, crop=(32, 64))
    with pytest.raises(EventDCError, match="strength"):
        build_semisyn(raw, dc, tmp_path / "x", blur_strength=-1)


def test_window_events_needs_frames_around_the_window():
    frames = np.zeros((2, 4, 4), np.float32)
    with pytest.raises(EventDCError, match="needs frames on both sides"):
        window_events(frames, np.array([0, 100]), 50, 200)


@pytest.mark.realdata
def test_slider_depth_frames_through_the_semisyn_event_path():
    """Real 25 Hz DAVIS frames (40 ms apart, so +-15 ms holds only the centre frame): the window is
    filled from interpolated sub-frames."""
    folder = shared_file("slider_depth")
    lines = [ln.split() for ln in (folder / "images.txt").read_text().splitlines() if ln.strip()]
    mid = len(lines) // 2
    picked = lines[mid - 1:mid + 2]
    stamps = np.array([round(float(t) * 1e6) for t, _ in picked], np.int64)
    frames = np.stack([cv2.imread(str(folder / p), cv2.IMREAD_GRAYSCALE) for _, p in picked]).astype(np.float32) / 255
    t = int(stamps[1])
    events = window_events(frames, stamps, t - 15000, t + 15000, max_px=0.5, preset="clean")
    assert (events.width, events.height) == (240, 180) and len(events) > 1000
    assert events.t.min() >= t - 15000 and events.t.max() < t + 15000
    assert events.t.max() - events.t.min() > 25000  # the whole window, not one burst
    assert (events.p > 0).any() and (events.p < 0).any()
    # The same call is deterministic (seeded), so a rebuilt dataset has identical events.
    assert window_events(frames, stamps, t - 15000, t + 15000, max_px=0.5, preset="clean") == events


def test_cli_build_semisyn(tmp_path, capsys):
    from eventdc.cli import main

    raw, dc = write_kitti(tmp_path)
    args = ["build", "semisyn", "--kitti-raw", str(raw), "--kitti-dc", str(dc), "--out", str(tmp_path / "o"),
            "--crop", "64", "32", "--blur-steps", "3", "--max-samples", "2"]
    assert main(args) == 0
    assert "2 samples in 1 sequences (2 written now)" in capsys.readouterr().out
    assert EventDCLayout(tmp_path / "o").size == (64, 32)
    assert main(args[:-4] + ["--crop", "999", "32"]) == 2
    assert "does not fit" in capsys.readouterr().err


def test_semisyn_sparse_from_the_raw_velodyne_scan(tmp_path):
    raw, dc = write_kitti(tmp_path)
    drive = raw / "2011_09_26" / DRIVE / "velodyne_points" / "data"
    for f in (3, 4):  # frame 2's scan is written by write_kitti
        np.array([[10, 1, -0.5, 0.3], [20, -2, 0.2, 0.9]], np.float32).tofile(drive / f"{f:010d}.bin")
    build_semisyn(raw, dc, tmp_path / "o", blur_strength=0.0, blur_steps=1, crop=(32, 64), sparse="velodyne:1")
    layout = EventDCLayout(tmp_path / "o")
    s = layout.read_sample(layout.split("train")[0])
    # velodyne (x fwd, y left, z up) -> camera: (-y, -z - 0.08, x - 0.27), then [I | 0.06] and K, crop (8, 8).
    for X, Y, Z in [(10, 1, -0.5), (20, -2, 0.2)]:
        xc, yc, zc = -Y + 0.06, -Z - 0.08, X - 0.27
        u = int(np.floor(60 * xc / zc + 39.5 + 0.5)) - 8
        v = int(np.floor(60 * yc / zc + 19.5 + 0.5)) - 8
        assert s["sparse"][v, u] == pytest.approx(zc, abs=1 / 256)
    assert np.count_nonzero(s["sparse"]) == 2
    with pytest.raises(EventDCError, match="velodyne:K"):
        build_semisyn(raw, dc, tmp_path / "x", sparse="lidar")


def test_semisyn_names_the_drive_when_neighbour_frames_are_missing(tmp_path):
    raw, dc = write_kitti(tmp_path)
    (raw / "2011_09_26" / DRIVE / "image_02" / "data" / "0000000001.png").unlink()
    with pytest.raises(EventDCError, match=r"image_02/data: frame 2: .*needs frames on both sides"):
        build_semisyn(raw, dc, tmp_path / "o", crop=(32, 64))
