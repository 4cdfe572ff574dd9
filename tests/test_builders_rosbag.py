"""``eventdc build rosbag`` end to end on tiny ROS1 and ROS2 bags of a known synthetic scene."""

import re

import numpy as np
import pytest
import yaml

from eventdc.datasets import EventDCDataset, EventDCLayout
from eventdc.datasets.builders.rosbag import build_rosbag, decode_image, elevation_beams
from eventdc.datasets.rigs import load_rig
from eventdc.errors import EventDCError
from eventdc.events.formats.rosbag import dvs_typestore

T0 = 1_000_000_000  # us
K_CAM = [50.0, 50.0, 31.5, 23.5]  # fx fy cx cy of the 64x48 colour camera
K_EV = [30.0, 30.0, 19.5, 15.5]  # of the 40x32 event camera
RINGS, STEP = 16, 8
# LiDAR (x forward, y left, z up) -> camera (x right, y down, z forward), 10 cm above the camera.
T_CAM_LIDAR = np.array([[0, -1, 0, 0], [0, 0, -1, 0.1], [1, 0, 0, 0], [0, 0, 0, 1]], float)
T_EV_CAM = np.array([[1, 0, 0, 0.05], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], float)
IMAGE_US = [25_000 + 50_000 * k for k in range(6)]  # the last one has no complete event window
SCAN_US = [28_000, 128_000, 228_000]
EVENTS_END_US = 250_000


def scene_points():
    """A wall at 10 m (11 columns x 16 rings) and a post at 5 m in front of its left part."""
    wall = [(10.0, y, -3.5 + 0.5 * r, r) for r in range(RINGS) for y in np.arange(-5.0, 5.5, 1.0)]
    post = [(5.0, 3.0, -3.5 + 0.5 * r, r) for r in range(4, 8)]
    return np.array(wall + post, np.float64)


def write_bag(path, ros2, compressed, with_ring=True, scan_shift_us=0, event_shift_us=0, rng=None,
              image_jitter_us=None, trigger_us=None):
    """``image_jitter_us``: added to each image's header stamp (a host's receive delay);
    ``trigger_us``: times (us after T0) of sensor_msgs/TimeReference messages on /cam/trigger."""
    from rosbags.typesys.stores.ros1_noetic import builtin_interfaces__msg__Time as Time

    store = dvs_typestore(ros2)
    T = store.types
    Header = T["std_msgs/msg/Header"]

    def header(t_us):
        t_ns = (T0 + t_us) * 1000
        return Header(**({} if ros2 else {"seq": 0}), stamp=Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9),
                      frame_id="f")

    if ros2:
        from rosbags.rosbag2 import Writer
        writer = Writer(path, version=8)
    else:
        from rosbags.rosbag1 import Writer
        writer = Writer(path)
    ser = store.serialize_cdr if ros2 else store.serialize_ros1
    img_type = "sensor_msgs/msg/CompressedImage" if compressed else "sensor_msgs/msg/Image"
    ramp = np.tile((2 * np.arange(64) + 20).astype(np.uint8), (48, 1))
    rgb = np.stack([ramp, ramp, np.full_like(ramp, 7)], axis=-1)
    events_written = []
    msgs = []
    for t, jitter in zip(IMAGE_US, image_jitter_us or [0] * len(IMAGE_US)):
        if compressed:
            import cv2
            ok, png = cv2.imencode(".png", rgb[..., ::-1])
            msg = T[img_type](header=header(t + jitter), format="png", data=png.ravel())
        else:
            msg = T[img_type](header=header(t + jitter), height=48, width=64, encoding="rgb8", is_bigendian=0,
                              step=64 * 3, data=rgb.ravel())
        msgs.append((t, "/cam/image", img_type, msg))
    for t in trigger_us or []:
        # The message is stamped on arrival (later); time_ref is the exposure's trigger.
        msg = T["sensor_msgs/msg/TimeReference"](header=header(t + 9000), time_ref=header(t).stamp, source="cam")
        msgs.append((t, "/cam/trigger", "sensor_msgs/msg/TimeReference", msg))
    pts = scene_points()
    fields = [("x", 0, 7), ("y", 4, 7), ("z", 8, 7), ("intensity", 12, 7)] + ([("ring", 16, 4)] if with_ring else [])
    fields.append(("t", 20, 6))
    PointField = T["sensor_msgs/msg/PointField"]
    for t in SCAN_US:
        rec = np.zeros(len(pts), np.dtype({"names": ["x", "y", "z", "intensity", "ring", "t"],
                                           "formats": ["<f4", "<f4", "<f4", "<f4", "<u2", "<u4"],
                                           "offsets": [0, 4, 8, 12, 16, 20], "itemsize": 24}))
        rec["x"], rec["y"], rec["z"], rec["ring"] = pts[:, 0], pts[:, 1], pts[:, 2], pts[:, 3]
        rec["t"] = np.arange(len(pts)) * 1000
        msg = T["sensor_msgs/msg/PointCloud2"](
            header=header(t + scan_shift_us), height=1, width=len(pts),
            fields=[PointField(name=n, offset=o, datatype=d, count=1) for n, o, d in fields],
            is_bigendian=False, point_step=24, row_step=24 * len(pts), data=rec.view(np.uint8).ravel(), is_dense=True)
        msgs.append((t, "/lidar/points", "sensor_msgs/msg/PointCloud2", msg))
    Event, EventArray = T["dvs_msgs/msg/Event"], T["dvs_msgs/msg/EventArray"]
    rng = rng or np.random.default_rng(0)
    for start in range(0, EVENTS_END_US, 5000):
        evs = []
        for t in np.sort(rng.integers(start, start + 5000, 60)):
            x, y, p = int(rng.integers(0, 40)), int(rng.integers(0, 32)), bool(rng.integers(0, 2))
            t_ns = (T0 + int(t) + event_shift_us) * 1000
            evs.append(Event(x=x, y=y, ts=Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9), polarity=p))
            events_written.append((x, y, T0 + int(t) + event_shift_us))
        msgs.append((start + 5000, "/dvs/events", "dvs_msgs/msg/EventArray",
                     EventArray(header=header(start), height=32, width=40, events=evs)))
    with writer:
        conns = {}
        for t, topic, mtype, msg in sorted(msgs, key=lambda m: m[0]):
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, mtype, typestore=store)
            writer.write(conns[topic], (T0 + t) * 1000, ser(msg, mtype))
    return np.array(events_written, np.int64)


def write_rig(path, triggers=None, **output):
    rig = {
        "name": "testrig",
        "topics": {"image": "/cam/image", "events": "/dvs/events", "lidar": "/lidar/points"},
        "camera": {"intrinsics": K_CAM, "resolution": [64, 48], "distortion": [0, 0, 0, 0]},
        "event_camera": {"intrinsics": K_EV, "resolution": [40, 32], "distortion": [0, 0, 0, 0]},
        "extrinsics": {"T_cam_lidar": T_CAM_LIDAR.tolist(), "T_event_cam": T_EV_CAM.tolist()},
        "lidar": {"beams": RINGS, "sparse_beam_step": STEP, "ring_field": "ring", "time_field": "t"},
        "output": {"view": "event", "occlusion_window": 3, **output},
    }
    if triggers is not None:
        rig["triggers"] = triggers
    path.write_text(yaml.safe_dump(rig))
    return path


def expected_pixels(K, x0=0, y0=0):
    """Pixel, depth and ring of every scene point in the event view, by hand (not via project_points)."""
    fx, fy, cx, cy = K
    out = []
    for X, Y, Z, r in scene_points():
        xc, yc, zc = -Y + 0.05, -Z + 0.1, X  # T_EV_CAM @ T_CAM_LIDAR
        out.append((int(np.floor(fx * xc / zc + cx + 0.5)) - x0, int(np.floor(fy * yc / zc + cy + 0.5)) - y0, zc, int(r)))
    return out


@pytest.mark.parametrize("ros2,compressed", [(False, False), (True, True)])
def test_build_rosbag_known_scene(tmp_path, ros2, compressed):
    bag = tmp_path / ("rec2" if ros2 else "rec.bag")
    written = write_bag(bag, ros2, compressed)
    crop = [32, 24] if ros2 else None
    rig = write_rig(tmp_path / "rig.yaml", crop=crop)
    stats = build_rosbag(bag, rig, tmp_path / "out")
    assert stats["samples"] == 5 and stats["skipped_events"] == 1 and stats["written"] == 5
    layout = EventDCLayout(tmp_path / "out")
    x0, y0 = (4, 4) if crop else (0, 0)
    W, H = crop or (40, 32)
    assert layout.size == (W, H)
    refs = layout.split("train")
    assert [r.index for r in refs] == [0, 1, 2, 3, 4]
    K = layout.calib(refs[0].sequence)["K"]
    np.testing.assert_allclose(K, [[30, 0, 19.5 - x0], [0, 30, 15.5 - y0], [0, 0, 1]])
    sample = layout.read_sample(refs[2])
    assert sample["timestamp_us"] == T0 + IMAGE_US[2]
    gt, sparse = sample["gt"], sample["sparse"]
    post = {(u, v) for u, v, z, r in expected_pixels(K_EV, x0, y0) if z == 5.0}
    checked = 0
    for u, v, z, ring in expected_pixels(K_EV, x0, y0):
        if not (0 <= u < W and 0 <= v < H):
            continue
        hidden = z == 10.0 and any(abs(u - pu) <= 1 and abs(v - pv) <= 1 for pu, pv in post)
        if hidden:  # the occlusion window removes wall points next to the nearer post
            assert gt[v, u] == 0
            continue
        assert gt[v, u] == pytest.approx(z, abs=1 / 256)
        assert sparse[v, u] == (pytest.approx(z, abs=1 / 256) if ring % STEP == 0 else 0)
        checked += 1
    assert checked > 40
    assert np.count_nonzero(sparse) < np.count_nonzero(gt) / 4
    assert set(np.unique(sparse[sparse > 0] > 0)) == {True} and np.all(gt[sparse > 0] == sparse[sparse > 0])
    # The event window holds exactly the written events of [t - 15 ms, t + 15 ms) inside the crop.
    t = T0 + IMAGE_US[2]
    sel = (written[:, 2] >= t - 15000) & (written[:, 2] < t + 15000)
    sel &= (written[:, 0] >= x0) & (written[:, 0] < x0 + W) & (written[:, 1] >= y0) & (written[:, 1] < y0 + H)
    assert len(sample["events"]) == int(sel.sum()) > 0
    assert sorted(zip(sample["events"].x.tolist(), sample["events"].y.tolist())) == sorted(
        (int(x) - x0, int(y) - y0) for x, y, _ in written[sel])
    # RGB: the ramp 2x+20 of the camera, seen through K_ev (identity rotation, infinite depth).
    u = np.arange(8, W - 8)
    x_cam = (u + x0 - 19.5) * 50 / 30 + 31.5
    np.testing.assert_allclose(sample["rgb"][H // 2, 8:W - 8, 0], 2 * x_cam + 20, atol=1.5)
    assert np.all(sample["rgb"][H // 2, 8:W - 8, 2] == 7)
    # And the torch side reads it.
    item = EventDCDataset(tmp_path / "out", "train")[0]
    assert item["rgb"].shape == (3, H, W) and item["events"].shape == (5, H, W)


def test_resume_after_a_crash_writes_only_the_rest(tmp_path, monkeypatch):
    from eventdc.datasets import layout as layout_mod

    bag = tmp_path / "rec.bag"
    write_bag(bag, False, False)
    rig = write_rig(tmp_path / "rig.yaml")
    real_add = layout_mod.SequenceWriter.add_sample
    calls = []

    def flaky(self, *a, **k):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real_add(self, *a, **k)

    monkeypatch.setattr(layout_mod.SequenceWriter, "add_sample", flaky)
    with pytest.raises(KeyboardInterrupt):
        build_rosbag(bag, rig, tmp_path / "out")
    assert not (tmp_path / "out" / "meta.yaml").exists()
    monkeypatch.setattr(layout_mod.SequenceWriter, "add_sample", real_add)
    stats = build_rosbag(bag, rig, tmp_path / "out")
    assert stats["written"] == 3 and stats["samples"] == 5
    build_rosbag(bag, rig, tmp_path / "ref")
    a, b = EventDCLayout(tmp_path / "out"), EventDCLayout(tmp_path / "ref")
    for ra, rb in zip(a.split("train"), b.split("train"), strict=True):
        sa, sb = a.read_sample(ra), b.read_sample(rb)
        np.testing.assert_array_equal(sa["gt"], sb["gt"])
        assert sa["events"] == sb["events"]
    again = build_rosbag(bag, rig, tmp_path / "out")
    assert again["written"] == 0 and again["samples"] == 5
    # Resuming with other settings is refused instead of mixing two builds.
    with pytest.raises(EventDCError, match="other parameters"):
        build_rosbag(bag, write_rig(tmp_path / "rig2.yaml", occlusion_window=5), tmp_path / "out")


def test_missing_ring_field_falls_back_to_elevation_bins(tmp_path, capsys):
    bag = tmp_path / "noring.bag"
    write_bag(bag, False, False, with_ring=False)
    stats = build_rosbag(bag, write_rig(tmp_path / "rig.yaml"), tmp_path / "out")
    assert stats["elevation_beams"] is True
    err = capsys.readouterr().err
    assert "no 'ring' field" in err and "binning elevation into 16 bins" in err
    sample = EventDCLayout(tmp_path / "out").read_sample(EventDCLayout(tmp_path / "out").split("train")[0])
    assert 0 < np.count_nonzero(sample["sparse"]) < np.count_nonzero(sample["gt"]) / 4


def test_elevation_beams_bins_evenly():
    elev = np.deg2rad(np.linspace(-10, 10, 8))
    xyz = np.column_stack([np.cos(elev), np.zeros(8), np.sin(elev)])
    assert elevation_beams(xyz, 8).tolist() == list(range(8))


def test_bad_inputs_are_named(tmp_path):
    bag = tmp_path / "rec.bag"
    write_bag(bag, False, False)
    rig = yaml.safe_load(write_rig(tmp_path / "rig.yaml").read_text())
    rig["topics"]["lidar"] = "/velodyne_points"
    (tmp_path / "r1.yaml").write_text(yaml.safe_dump(rig))
    with pytest.raises(EventDCError, match="no lidar topic '/velodyne_points'.*/lidar/points"):
        build_rosbag(bag, tmp_path / "r1.yaml", tmp_path / "o1")
    rig = yaml.safe_load(write_rig(tmp_path / "rig.yaml").read_text())
    rig["extrinsics"]["T_cam_lidar"][0][0] = 2.0
    (tmp_path / "r2.yaml").write_text(yaml.safe_dump(rig))
    with pytest.raises(EventDCError, match="T_cam_lidar has no rotation") as info:
        load_rig(tmp_path / "r2.yaml")
    assert "r2.yaml" in str(info.value)
    rig["extrinsics"]["T_cam_lidar"] = [[1, 0], [0, 1]]
    (tmp_path / "r3.yaml").write_text(yaml.safe_dump(rig))
    with pytest.raises(EventDCError, match="4x4"):
        load_rig(tmp_path / "r3.yaml")
    rig = yaml.safe_load(write_rig(tmp_path / "rig.yaml").read_text())
    rig["camera"]["intrinsics"] = [-5, 50, 31.5, 23.5]
    (tmp_path / "r4.yaml").write_text(yaml.safe_dump(rig))
    with pytest.raises(EventDCError, match="camera: K must have positive focal lengths"):
        load_rig(tmp_path / "r4.yaml")
    late = tmp_path / "late.bag"
    write_bag(late, False, False, scan_shift_us=10_000_000)
    with pytest.raises(EventDCError, match="timestamps do not overlap: images .* LiDAR"):
        build_rosbag(late, tmp_path / "rig.yaml", tmp_path / "o2")
    early = tmp_path / "early.bag"
    write_bag(early, False, False, event_shift_us=-5_000_000)
    with pytest.raises(EventDCError, match="timestamps do not overlap: .* events 99[0-9]+..99[0-9]+ us"):
        build_rosbag(early, tmp_path / "rig.yaml", tmp_path / "o3")
    rig = yaml.safe_load(write_rig(tmp_path / "rig.yaml").read_text())
    rig["event_camera"]["resolution"] = [346, 260]
    (tmp_path / "r5.yaml").write_text(yaml.safe_dump(rig))
    with pytest.raises(EventDCError, match="40x32 sensor, the rig's event_camera resolution is 346x260"):
        build_rosbag(bag, tmp_path / "r5.yaml", tmp_path / "o4")


def test_preset_supplies_topics_and_crop(tmp_path):
    rig = yaml.safe_load(write_rig(tmp_path / "rig.yaml").read_text())
    del rig["topics"], rig["output"]
    rig["preset"] = "fusionportable"
    rig["event_camera"]["resolution"] = [346, 260]
    (tmp_path / "fp.yaml").write_text(yaml.safe_dump(rig))
    loaded = load_rig(tmp_path / "fp.yaml")
    assert loaded.output["crop"] == [320, 256] and loaded.output["view"] == "event"
    assert loaded.topics["events"].endswith("events") and loaded.lidar["sparse_beam_step"] == 8
    with pytest.raises(EventDCError, match="preset without calibration"):
        load_rig("fusionportable")


def test_decode_image_encodings():
    from types import SimpleNamespace as NS

    grey = np.arange(12, dtype=np.uint8).reshape(3, 4)
    out = decode_image(NS(encoding="mono8", height=3, width=4, step=4, is_bigendian=0, data=grey.ravel()),
                       "sensor_msgs/msg/Image")
    assert out.shape == (3, 4, 3) and np.all(out[..., 1] == grey)
    bgr = np.zeros((2, 2, 3), np.uint8)
    bgr[..., 0] = 200  # blue
    out = decode_image(NS(encoding="bgr8", height=2, width=2, step=6, is_bigendian=0, data=bgr.ravel()),
                       "sensor_msgs/msg/Image")
    assert np.all(out[..., 2] == 200) and np.all(out[..., 0] == 0)
    with pytest.raises(EventDCError, match="unsupported image encoding"):
        decode_image(NS(encoding="yuv422", height=2, width=2, step=4, is_bigendian=0, data=bytes(8)),
                     "sensor_msgs/msg/Image")


@pytest.mark.parametrize("model,dist", [("radtan", [-0.2, 0.05, 0.001, -0.002]), ("equidistant", [0.1, -0.05, 0.01, 0])])
def test_camera_point_map_undoes_the_distortion(model, dist):
    import cv2

    from eventdc.datasets.camera import Camera

    cam = Camera.from_intrinsics([60, 62, 40, 30], 80, 60, dist, model)
    pmap = cam.point_map()
    # Distort a few ideal pinhole points with OpenCV's forward model; the map must send them back.
    ideal = np.array([[20.0, 15.0], [40.0, 30.0], [61.0, 44.0]])
    rays = np.column_stack([(ideal - [40, 30]) / [60, 62], np.ones(3)])[:, None, :]
    proj = cv2.fisheye.projectPoints if model == "equidistant" else cv2.projectPoints
    distorted = proj(rays, np.zeros(3), np.zeros(3), cam.K, np.asarray(dist, float))[0].reshape(-1, 2)
    for (u, v), (ud, vd) in zip(ideal, distorted):
        x0, y0 = int(np.floor(ud)), int(np.floor(vd))
        fx, fy = ud - x0, vd - y0  # bilinear read of the map at the sub-pixel distorted position
        m = pmap[y0:y0 + 2, x0:x0 + 2]
        val = (m[0, 0] * (1 - fx) * (1 - fy) + m[0, 1] * fx * (1 - fy) + m[1, 0] * (1 - fx) * fy + m[1, 1] * fx * fy)
        np.testing.assert_allclose(val, [u, v], atol=0.05)
    with pytest.raises(EventDCError, match="equidistant model needs 4"):
        Camera.from_intrinsics([60, 62, 40, 30], 80, 60, [0.1], "equidistant")


def test_cli_build_rosbag(tmp_path, capsys):
    from eventdc.cli import main

    bag = tmp_path / "rec.bag"
    write_bag(bag, False, False)
    rig = write_rig(tmp_path / "rig.yaml")
    assert main(["build", "rosbag", "--bag", str(bag), "--rig", str(rig), "--out", str(tmp_path / "out"),
                 "--sequence", "run1", "--split", "val"]) == 0
    assert "run1: 5 samples" in capsys.readouterr().out
    assert EventDCLayout(tmp_path / "out").split("val")[0].sequence == "run1"
    assert main(["build", "rosbag", "--bag", str(tmp_path / "nope.bag"), "--rig", str(rig), "--out",
                 str(tmp_path / "o2")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("error: ") and "nope.bag" in err[-1]


def test_camera_view_moves_events_into_the_rgb_camera(tmp_path):
    bag = tmp_path / "rec.bag"
    written = write_bag(bag, False, False)
    build_rosbag(bag, write_rig(tmp_path / "rig.yaml", view="camera", occlusion_window=0), tmp_path / "out")
    layout = EventDCLayout(tmp_path / "out")
    assert layout.size == (64, 48)
    s = layout.read_sample(layout.split("train")[1])
    fx, fy, cx, cy = K_CAM
    for X, Y, Z, _ in scene_points()[:20]:
        xc, yc, zc = -Y, -Z + 0.1, X
        u, v = int(np.floor(fx * xc / zc + cx + 0.5)), int(np.floor(fy * yc / zc + cy + 0.5))
        if 0 <= u < 64 and 0 <= v < 48:
            assert s["gt"][v, u] == pytest.approx(zc, abs=1 / 256)
    # Events: event pixel -> camera pixel through K_cam K_ev^-1 (identity rotation), rounded.
    t = T0 + IMAGE_US[1]
    sel = written[(written[:, 2] >= t - 15000) & (written[:, 2] < t + 15000)]
    u = np.floor((sel[:, 0] - 19.5) * 50 / 30 + 31.5 + 0.5)
    v = np.floor((sel[:, 1] - 15.5) * 50 / 30 + 23.5 + 0.5)
    inside = (u >= 0) & (u < 64) & (v >= 0) & (v < 48)
    assert len(s["events"]) == int(inside.sum()) > 0
    assert sorted(zip(s["events"].x.tolist(), s["events"].y.tolist())) == sorted(
        zip(u[inside].astype(int).tolist(), v[inside].astype(int).tolist()))
    np.testing.assert_array_equal(s["rgb"][10, 5:60, 1], 2 * np.arange(5, 60) + 20)


def test_point_time_field_limits_points_to_the_image_time(tmp_path):
    bag = tmp_path / "rec.bag"
    write_bag(bag, False, False)
    full = build_rosbag(bag, write_rig(tmp_path / "a.yaml", occlusion_window=0), tmp_path / "a")
    # Scan 0 is stamped 3 ms after image 0; point k has t = k us, so 3050 us keeps points 0..50.
    cut = build_rosbag(bag, write_rig(tmp_path / "b.yaml", occlusion_window=0, max_point_dt_us=3050), tmp_path / "b")
    assert full["samples"] == cut["samples"]
    a, b = EventDCLayout(tmp_path / "a"), EventDCLayout(tmp_path / "b")
    ga = a.read_sample(a.split("train")[0])["gt"]
    gb = b.read_sample(b.split("train")[0])["gt"]
    visible = [(v, u) for u, v, _, _ in expected_pixels(K_EV) if 0 <= u < 40 and 0 <= v < 32]
    kept = [(v, u) for k, (u, v, _, _) in enumerate(expected_pixels(K_EV)) if k <= 50 and 0 <= u < 40 and 0 <= v < 32]
    assert np.count_nonzero(ga) == len(set(visible)) and np.count_nonzero(gb) == len(set(kept)) < len(set(visible))


def test_view_maps_match_opencv_at_infinity_and_the_plane_in_closed_form():
    import cv2

    from eventdc.datasets.camera import Camera
    from eventdc.geometry import rotation_xyz

    cam = Camera.from_intrinsics([60, 62, 40, 30], 80, 60, [-0.2, 0.05, 0.001, -0.002], "radtan")
    R = rotation_xyz(0.02, -0.03, 0.01)
    P = np.array([[50.0, 0, 30], [0, 50.0, 20], [0, 0, 1]])
    mx, my = cam.view_maps(64, 48, P, R)
    rx, ry = cv2.initUndistortRectifyMap(cam.K, cam.dist, R, P, (64, 48), cv2.CV_32FC1)
    np.testing.assert_allclose(mx, rx, atol=2e-3)
    np.testing.assert_allclose(my, ry, atol=2e-3)
    # Undistorted camera, view 0.1 m to its right (X_view = X_cam - 0.1): through the plane Z = 5 m,
    # view pixel u samples camera pixel fx_c * ((u - cx_v) / fx_v + 0.1 / 5) + cx_c.
    pin = Camera.from_intrinsics([60, 60, 40, 30], 80, 60)
    mx, _ = pin.view_maps(64, 48, P, None, [-0.1, 0, 0], plane_depth_m=5.0)
    u = np.arange(64)
    np.testing.assert_allclose(mx[24], 60 * ((u - 30) / 50 + 0.1 / 5) + 40, atol=1e-3)


def test_rgb_plane_depth_shifts_the_image_by_the_baseline(tmp_path):
    bag = tmp_path / "rec.bag"
    write_bag(bag, False, False)
    build_rosbag(bag, write_rig(tmp_path / "rig.yaml", rgb_plane_depth_m=1.0), tmp_path / "out")
    layout = EventDCLayout(tmp_path / "out")
    rgb = layout.read_sample(layout.split("train")[0])["rgb"]
    # T_event_cam moves 5 cm along x: through Z = 1 m, x_cam/z = x_ev/z - 0.05.
    u = np.arange(8, 32)
    x_cam = 50 * ((u - 19.5) / 30 - 0.05) + 31.5
    np.testing.assert_allclose(rgb[16, 8:32, 0], 2 * x_cam + 20, atol=0.75)
    with pytest.raises(EventDCError, match="rgb_plane_depth_m must be a positive"):
        load_rig(write_rig(tmp_path / "bad.yaml", rgb_plane_depth_m=-2))


# Header stamps that lag or lead the exposure by a few ms, as a host's receive time does.
JITTER_US = [4000, -3000, 6000, 2500, -1500, 5000]


def window_events(written, t):
    """(x, y) of the written events in [t - 15 ms, t + 15 ms), sorted."""
    sel = written[(written[:, 2] >= t - 15000) & (written[:, 2] < t + 15000)]
    return sorted((int(x), int(y)) for x, y, _ in sel)


def sample_times_and_events(out):
    layout = EventDCLayout(out)
    samples = {r.index: layout.read_sample(r) for r in layout.split("train")}
    return {i: s["timestamp_us"] for i, s in samples.items()}, {
        i: sorted(zip(s["events"].x.tolist(), s["events"].y.tolist())) for i, s in samples.items()}


def test_trigger_topic_gives_the_image_times(tmp_path):
    bag = tmp_path / "rec.bag"
    # Image 3's trigger is lost; a spurious one at 150 ms is nearer no image than that image's own.
    triggers = [t for k, t in enumerate(IMAGE_US) if k != 3] + [150_000]
    written = write_bag(bag, False, False, image_jitter_us=JITTER_US, trigger_us=triggers)
    plain = build_rosbag(bag, write_rig(tmp_path / "a.yaml"), tmp_path / "a")
    times, _ = sample_times_and_events(tmp_path / "a")
    assert plain["untriggered"] == 0 and times[2] == T0 + IMAGE_US[2] + JITTER_US[2]
    stats = build_rosbag(bag, write_rig(tmp_path / "b.yaml", triggers={"topic": "/cam/trigger"}), tmp_path / "b")
    assert stats["untriggered"] == 1 and stats["samples"] == 4  # image 5 still lacks a complete event window
    times, events = sample_times_and_events(tmp_path / "b")
    assert times == {k: T0 + IMAGE_US[k] for k in (0, 1, 2, 4)}
    for k, t in times.items():
        assert events[k] == window_events(written, t) != []


def test_trigger_file_of_the_event_camera_aligns_the_frames(tmp_path, capsys):
    from eventdc.cli import main
    from eventdc.events.formats import write_raw
    from eventdc.events.stream import EventStream, TriggerStream

    bag = tmp_path / "rec.bag"
    written = write_bag(bag, False, False, image_jitter_us=JITTER_US)
    # The event camera's clock starts 1 ms before the first image; channel 1 carries the exposures
    # (rising at the trigger, falling 500 us later), channel 0 something else.
    device = np.array(IMAGE_US) - IMAGE_US[0] + 1000
    t = np.concatenate([device, device + 500, [3000, 90_000]])
    channel = np.array([1] * 12 + [0, 0])
    polarity = np.array([1] * 6 + [0] * 6 + [1, 1])
    order = np.argsort(t, kind="stable")
    raw = tmp_path / "cam.raw"
    events = EventStream(np.array([1, 2]), np.array([1, 2]), np.array([0, 200_000]), np.array([1, 0]), 40, 32)
    write_raw(raw, events, "3.0", triggers=TriggerStream(t[order], channel[order], polarity[order]))
    offset = T0 + IMAGE_US[0] - 1000
    rig = write_rig(tmp_path / "rig.yaml", triggers={"file": "cam.raw", "channel": 1, "clock_offset_us": offset})
    assert main(["build", "rosbag", "--bag", str(bag), "--rig", str(rig), "--out", str(tmp_path / "out")]) == 0
    assert "5 samples" in capsys.readouterr().out
    times, events = sample_times_and_events(tmp_path / "out")
    assert times == {k: T0 + IMAGE_US[k] for k in range(5)}
    assert all(events[k] == window_events(written, times[k]) for k in times)
    # Falling edges are the exposure ends: 500 us later.
    rig = write_rig(tmp_path / "fall.yaml", triggers={"file": str(raw), "channel": 1, "edge": "falling",
                                                      "clock_offset_us": offset})
    build_rosbag(bag, rig, tmp_path / "fall")
    assert sample_times_and_events(tmp_path / "fall")[0] == {k: T0 + IMAGE_US[k] + 500 for k in range(5)}


@pytest.mark.parametrize("triggers,message", [
    ({"file": "cam.raw", "channel": 5}, "no rising trigger on channel 5 (triggers per channel: 1: 1)"),
    ({"file": "cam.raw", "channel": 1}, "no image stamp lies within triggers.max_dt_us=20000 of a trigger"),
    ({"file": "missing.raw"}, "trigger file not found"),
    ({"topic": "/nope"}, "no trigger topic '/nope' in the bag"),
    ({"topic": "/cam/image", "file": "cam.raw"}, "triggers takes a topic or a file, not both"),
    ({"file": "cam.raw", "edge": "up"}, "triggers.edge must be one of rising, falling, both"),
    ({"file": "cam.raw", "max_dt_us": 0}, "triggers.max_dt_us must be an integer >= 1"),
    ({"file": "cam.raw", "clock_offset_us": 1.5}, "triggers.clock_offset_us must be an integer"),
    ({"fiel": "cam.raw"}, "triggers has unknown keys ['fiel']"),
])
def test_bad_trigger_settings_are_named(tmp_path, triggers, message):
    from eventdc.events.formats import write_raw
    from eventdc.events.stream import EventStream, TriggerStream

    bag = tmp_path / "rec.bag"
    write_bag(bag, False, False)
    events = EventStream(np.array([1]), np.array([1]), np.array([0]), np.array([1]), 40, 32)
    write_raw(tmp_path / "cam.raw", events, "3.0", triggers=TriggerStream(np.array([5]), np.array([1]), np.array([1])))
    with pytest.raises(EventDCError, match=re.escape(message)):
        build_rosbag(bag, write_rig(tmp_path / "rig.yaml", triggers=triggers), tmp_path / "out")
