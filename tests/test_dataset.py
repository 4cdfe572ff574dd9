import numpy as np
import pytest

from eventdc.cli import main
from eventdc.datasets import (Augment, DatasetWriter, EventDCDataset, EventDCLayout, build_dataset,
                              hflip_sample, make_meta)
from eventdc.errors import EventDCError
from eventdc.events import EventStream


def make_sample(rng, h=32, w=48):
    gt = np.round(rng.uniform(1, 60, (h, w)) * 256) / 256
    gt[:2] = 0
    sparse = gt * (rng.random((h, w)) < 0.1)
    return {"rgb": rng.integers(0, 256, (h, w, 3), dtype=np.uint8), "sparse": sparse.astype(np.float32),
            "gt": gt.astype(np.float32), "motion": (rng.random((h, w)) < 0.2).astype(np.uint8) * 255}


def write_dataset(root, rng, n=3, h=32, w=48):
    writer = DatasetWriter(root, make_meta("unit", w, h, (-15000, 15000), generator={"seed": 1}))
    K = np.array([[40.0, 0, 23.5], [0, 40.0, 15.5], [0, 0, 1]])
    seq = writer.sequence("seq_a", K, extrinsics={"T_cam_lidar": np.eye(4)})
    samples = []
    t = np.sort(rng.integers(0, 20000 + 100000 * n, 5000))
    events = EventStream(rng.integers(0, w, 5000), rng.integers(0, h, 5000), t, rng.choice([-1, 1], 5000), w, h)
    for i in range(n):
        s = make_sample(rng, h, w)
        seq.add_sample(i, s["rgb"], s["sparse"], s["gt"], 20000 + 100000 * i, motion=s["motion"])
        samples.append(s)
    seq.write_events(events)
    writer.write_splits({"train": [f"seq_a/{i:06d}" for i in range(n)], "test": ["seq_a/000001"]})
    writer.finish()
    return samples, events, K


def test_writer_reader_roundtrip_is_exact(tmp_path, rng):
    samples, events, K = write_dataset(tmp_path, rng)
    layout = EventDCLayout(tmp_path)
    assert layout.size == (48, 32) and layout.meta["generator"] == {"seed": 1}
    for i, ref in enumerate(layout.split("train")):
        raw = layout.read_sample(ref)
        for key in ("rgb", "sparse", "gt", "motion"):
            assert np.array_equal(raw[key], samples[i][key]), key
        t_mid = 20000 + 100000 * i
        assert raw["events"] == events.slice_time(t_mid - 15000, t_mid + 15000)
        assert np.array_equal(raw["K"], K)
    assert layout.calib("seq_a")["extrinsics"]["T_cam_lidar"] == np.eye(4).tolist()


def test_torch_dataset_dict_sample(tmp_path, rng):
    samples, events, _ = write_dataset(tmp_path, rng)
    ds = build_dataset("eventdc", root=tmp_path, split="test", representation={"name": "counts"})
    s = ds[0]
    assert s["rgb"].shape == (3, 32, 48) and s["rgb"].max() <= 1.0
    assert s["sparse"].shape == s["gt"].shape == s["valid"].shape == s["motion"].shape == (1, 32, 48)
    assert bool(s["valid"].any()) and not bool(s["valid"][0, :2].any())
    window = events.slice_time(100000 + 20000 - 15000, 100000 + 20000 + 15000)
    assert s["events"].shape == (2, 32, 48) and int(s["events"].sum()) == len(window)
    assert s["meta"]["timestamp_us"] == 120000


def test_hflip_moves_events_with_pixels_and_keeps_K_consistent(tmp_path, rng):
    write_dataset(tmp_path, rng)
    layout = EventDCLayout(tmp_path)
    raw = layout.read_sample(layout.split("test")[0])
    flipped = hflip_sample(raw)
    W = raw["gt"].shape[1]
    assert np.array_equal(flipped["gt"], raw["gt"][:, ::-1])
    assert np.array_equal(flipped["events"].x, W - 1 - raw["events"].x.astype(int))
    # A 3D point projects to x with K and to W-1-x with the flipped K after mirroring X.
    X = np.array([1.3, -0.4, 7.0])
    u = raw["K"] @ X
    u_f = flipped["K"] @ (X * [-1, 1, 1])
    assert u_f[0] / u_f[2] == pytest.approx(W - 1 - u[0] / u[2])


def test_augment_crop_is_deterministic_and_consistent(tmp_path, rng):
    write_dataset(tmp_path, rng)
    aug = Augment(crop_size=(16, 24))
    ds = EventDCDataset(tmp_path, "train", representation="counts", augment=aug, seed=3)
    a, b = ds[1], ds[1]
    assert a["gt"].shape == (1, 16, 24)
    assert all(bool((a[k] == b[k]).all()) for k in ("rgb", "gt", "events", "K"))
    raw = ds.raw(1)
    out = Augment(crop_size=(16, 24), hflip=False)(raw, np.random.default_rng(5))
    x0 = int(raw["K"][0, 2] - out["K"][0, 2])
    y0 = int(raw["K"][1, 2] - out["K"][1, 2])
    assert np.array_equal(out["gt"], raw["gt"][y0:y0 + 16, x0:x0 + 24])
    assert len(out["events"]) == int(((raw["events"].x >= x0) & (raw["events"].x < x0 + 24)
                                      & (raw["events"].y >= y0) & (raw["events"].y < y0 + 16)).sum())


def test_missing_and_corrupt_dataset_files(tmp_path, rng):
    write_dataset(tmp_path, rng)
    with pytest.raises(EventDCError, match="no meta.yaml"):
        EventDCLayout(tmp_path / "seq_a")
    (tmp_path / "seq_a" / "events.h5").write_bytes(b"\x89HDF\r\n\x1a\n garbage")
    layout = EventDCLayout(tmp_path)
    with pytest.raises(EventDCError, match=r"events\.h5: not a readable HDF5 file"):
        layout.read_sample(layout.split("test")[0])


def test_unreadable_events_h5_is_one_line_cli_error(tmp_path, capsys):
    bad = tmp_path / "events.h5"
    bad.write_bytes(b"not hdf5 at all")
    assert main(["events", "info", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(bad) in err


def test_read_sample_uses_a_given_events_file_even_when_empty(tmp_path, rng):
    from eventdc.events import write_dsec_h5
    write_dataset(tmp_path, rng)
    write_dsec_h5(tmp_path / "seq_a" / "events.h5", EventStream.empty(48, 32))
    layout = EventDCLayout(tmp_path)
    with layout.events_file("seq_a") as f:
        raw = layout.read_sample(layout.split("test")[0], events=f)
        assert len(raw["events"]) == 0
        assert f._h5.id.valid  # still open: the caller owns it


def test_training_crop_sees_the_full_frame_voxel_grid(tmp_path, rng):
    """A training crop's voxel grid is the crop of the full-frame grid: same bins, same normalisation
    (mean/std of the frame's non-zero cells), whatever the crop and flip."""
    write_dataset(tmp_path, rng)
    full = build_dataset("eventdc", root=tmp_path, split="train")
    cropped = build_dataset("eventdc", root=tmp_path, split="train", augment=Augment(crop_size=(16, 24), hflip=True,
                                                                                     brightness=0, contrast=0,
                                                                                     saturation=0))
    for i in range(len(full)):
        whole, crop = full[i], cropped[i]
        gt = whole["gt"][0].numpy()
        # Find the crop box from the GT (random uint16-quantised values: unique 16x24 windows).
        for flip in (False, True):
            g = gt[:, ::-1] if flip else gt
            hits = [(y, x) for y in range(32 - 16 + 1) for x in range(48 - 24 + 1)
                    if np.array_equal(g[y:y + 16, x:x + 24], crop["gt"][0].numpy())]
            if hits:
                (y0, x0), = hits
                grid = whole["events"].flip(-1) if flip else whole["events"]
                np.testing.assert_array_equal(crop["events"].numpy(), grid[:, y0:y0 + 16, x0:x0 + 24].numpy())
                break
        else:
            raise AssertionError("crop not found in the full frame")


def test_voxel_bins_span_the_event_window_not_the_events(tmp_path, rng):
    """The dataset's voxel grid spans t +- 15 ms: an event at the image time lands in the middle bin
    even when the window's events cover only part of it (E2VID's events-span stays an option)."""
    writer = DatasetWriter(tmp_path, make_meta("unit", 8, 8, (-15000, 15000)))
    seq = writer.sequence("s", np.eye(3))
    s = make_sample(rng, 8, 8)
    seq.add_sample(0, s["rgb"], s["sparse"], s["gt"], 100000)
    # Two events: one at the image time, one 5 ms later (the window is 85-115 ms).
    seq.write_events(EventStream(np.array([1, 2]), np.array([1, 2]), np.array([100000, 105000]),
                                 np.array([1, 1]), 8, 8))
    writer.write_splits({"train": ["s/000000"]})
    writer.finish()
    window = build_dataset("eventdc", root=tmp_path, split="train",
                           representation={"name": "voxel", "normalize": False})[0]["events"]
    assert window[2, 1, 1] == 1.0 and window[:, 1, 1].sum() == 1.0  # bin (5-1)/2 = 2 is the image time
    # 105 ms is 2/3 of the way from the middle bin (100 ms) to bin 3 (107.5 ms).
    np.testing.assert_allclose(window[:, 2, 2].numpy(), [0, 0, 1 / 3, 2 / 3, 0], atol=1e-6)
    span = build_dataset("eventdc", root=tmp_path, split="train",
                         representation={"name": "voxel", "normalize": False, "time_span": "events"})[0]["events"]
    assert span[0, 1, 1] == 1.0 and span[4, 2, 2] == 1.0  # first and last event at the end bins


# A LiDAR x forward, y left, z up, at the camera centre: camera (x right, y down, z forward).
CAMERA_FROM_LIDAR = np.array([[0.0, -1, 0, 0], [0, 0, -1, 0], [1, 0, 0, 0], [0, 0, 0, 1]])


def write_swept_dataset(root, rng, sweep, h=32, w=48):
    writer = DatasetWriter(root, make_meta("unit", w, h, (-15000, 15000)))
    K = np.array([[40.0, 0, 23.5], [0, 40.0, 15.5], [0, 0, 1]])
    seq = writer.sequence("seq_a", K, {"camera_from_lidar": CAMERA_FROM_LIDAR}, lidar_sweep=sweep)
    s = make_sample(rng, h, w)
    seq.add_sample(0, s["rgb"], s["sparse"], s["gt"], 20000, motion=s["motion"])
    seq.write_events(EventStream(np.array([1]), np.array([1]), np.array([20000]), np.array([1]), w, h))
    writer.write_splits({"train": ["seq_a/000000"]})
    writer.finish()
    return s, K


def test_lidar_sweep_gives_each_point_its_capture_instant(tmp_path, rng):
    # Closed form for this rig: a point at column u has azimuth -atan((u - cx) / f), and the sweep
    # (clockwise, 10 Hz) passes azimuth 0 latency before the image.
    s, K = write_swept_dataset(tmp_path, rng, {"rate_hz": 10.0, "latency_us": 20000})
    layout = EventDCLayout(tmp_path)
    assert "sparse_time" not in layout.read_sample(layout.split("train")[0])  # only on request
    raw = layout.read_sample(layout.split("train")[0], point_times=True)
    v, u = np.nonzero(s["sparse"] > 0)
    expected = -0.02 + np.arctan((u - K[0, 2]) / K[0, 0]) / (2 * np.pi * 10.0)
    np.testing.assert_allclose(raw["sparse_time"][v, u], expected, atol=1e-7)
    assert (raw["sparse_time"][s["sparse"] == 0] == 0).all()
    # It is an image of the sample: cropped and flipped with the depth it belongs to.
    out = Augment(crop_size=(16, 24), hflip=True, brightness=0, contrast=0, saturation=0)
    for seed in range(4):
        aug = out(raw, np.random.default_rng(seed))
        assert np.array_equal(aug["sparse_time"] != 0, aug["sparse"] > 0)
        assert np.isin(aug["sparse_time"][aug["sparse"] > 0], raw["sparse_time"][v, u]).all()
    sample = EventDCDataset(tmp_path, "train", representation="counts", point_times=True)[0]
    assert sample["sparse_time"].shape == (1, 32, 48)


def test_lidar_sweep_errors_name_the_calibration(tmp_path, rng):
    write_swept_dataset(tmp_path, rng, None)
    layout = EventDCLayout(tmp_path)
    assert "sparse_time" not in layout.read_sample(layout.split("train")[0], point_times=True)  # no sweep
    calib = tmp_path / "seq_a" / "calib.yaml"
    calib.write_text(calib.read_text() + "lidar_sweep: {rate_hz: fast}\n")
    with pytest.raises(EventDCError, match=r"calib\.yaml: lidar_sweep needs numbers rate_hz, latency_us"):
        EventDCLayout(tmp_path).read_sample(layout.split("train")[0], point_times=True)


def test_lidar_motion_is_a_kitti_flow_png_read_on_request_and_flipped_with_its_sign(tmp_path, rng):
    import cv2

    from eventdc.datasets.transforms import hflip_sample

    writer = DatasetWriter(tmp_path, make_meta("unit", 48, 32, (-15000, 15000)))
    K = np.array([[40.0, 0, 23.5], [0, 40.0, 15.5], [0, 0, 1]])
    seq = writer.sequence("seq_a", K, {"camera_from_lidar": CAMERA_FROM_LIDAR},
                          lidar_sweep={"rate_hz": 10.0, "latency_us": 20000})
    s = make_sample(rng)
    motion = np.zeros((32, 48, 2), np.float32)
    v, u = np.nonzero(s["sparse"] > 0)
    motion[v, u] = np.round(rng.uniform(-20, 20, (len(v), 2)) * 64) / 64  # on the format's 1/64 px grid
    seq.add_sample(0, s["rgb"], s["sparse"], s["gt"], 20000, motion=s["motion"], lidar_motion=motion)
    seq.write_events(EventStream(np.array([1]), np.array([1]), np.array([20000]), np.array([1]), 48, 32))
    writer.write_splits({"train": ["seq_a/000000"]})
    writer.finish()
    # KITTI's flow format, read as its devkit does: channels R, G, B = u * 64 + 2^15, v * 64 + 2^15, valid.
    raw_png = cv2.imread(str(tmp_path / "seq_a" / "lidar_motion" / "000000.png"), cv2.IMREAD_UNCHANGED)[..., ::-1]
    assert raw_png.dtype == np.uint16
    np.testing.assert_array_equal(raw_png[..., 2], (s["sparse"] > 0).astype(np.uint16))
    np.testing.assert_array_equal((raw_png[v, u, :2].astype(np.float64) - 2 ** 15) / 64, motion[v, u])
    layout = EventDCLayout(tmp_path)
    assert "lidar_motion" not in layout.read_sample(layout.split("train")[0])  # only on request
    raw = layout.read_sample(layout.split("train")[0], lidar_motion=True)
    np.testing.assert_array_equal(raw["lidar_motion"], motion)
    flipped = hflip_sample(raw)  # a motion to the right is one to the left in the mirror
    np.testing.assert_array_equal(flipped["lidar_motion"][:, ::-1, 0], -motion[..., 0])
    np.testing.assert_array_equal(flipped["lidar_motion"][:, ::-1, 1], motion[..., 1])
    sample = EventDCDataset(tmp_path, "train", representation="counts", lidar_motion=True)[0]
    assert sample["lidar_motion"].shape == (2, 32, 48)


def test_lidar_motion_on_a_dataset_without_it_names_the_file(tmp_path, rng):
    write_dataset(tmp_path, rng, n=1)
    layout = EventDCLayout(tmp_path)
    with pytest.raises(EventDCError, match="no lidar_motion.*regenerate") as err:
        layout.read_sample(layout.split("train")[0], lidar_motion=True)
    assert "lidar_motion/000000.png" in str(err.value)


def test_evaluation_does_not_ask_for_the_training_only_lidar_motion(tmp_path, rng):
    from eventdc.runtime.data import build_eval_dataset

    write_dataset(tmp_path, rng, n=1)
    ds = build_eval_dataset(str(tmp_path), "train", {"dataset": "eventdc", "representation": {"name": "counts"},
                                                     "options": {"lidar_motion": True}})
    assert "lidar_motion" not in ds[0]
