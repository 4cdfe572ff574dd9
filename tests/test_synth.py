"""Geometry and physics of the data engine, on closed-form scenes and on generated ones."""

import math

import cv2
import numpy as np
import pytest

from eventdc.errors import EventDCError
from eventdc.geometry import project_points, project_to_pixels, sweep_times
from eventdc.synth import render as R
from eventdc.synth.config import make_config
from eventdc.synth.engine import SequenceEngine, frame_time_us
from eventdc.synth.scene import ROAD_HALF_WIDTH, SceneBuilder, make_scene
from eventdc.synth.lidars import LIDAR_MODELS
from eventdc.synth.sensors import hat_weights, intrinsics

W, H = 128, 64
FLAT_ROAD = np.array([0.0, 50.0, 3.5, 3.3, 0.15, 1.0])  # a 100 m wide road: one flat ground plane


def small(**kw):
    base = dict(width=W, height=H, max_renders=120, lidar_columns=2048)
    base.update(kw)
    return make_config("fullsyn-cpu", base)


def box_scene(boxes, lighting="day", camera_height=1.6):
    """A static camera at the origin looking along +x; ``boxes`` = (x, y, speed_y, half sizes, albedo)."""
    b = SceneBuilder()
    for x, y, vy, half, albedo in boxes:
        heading = math.pi / 2 if vy >= 0 else -math.pi / 2
        body = b.body("box", x, y, heading if vy else 0.0, abs(vy))
        size = (half[1], half[0], half[2]) if vy else half  # the body's x axis is its heading
        b.prim(body, R.BOX, (0, 0, half[2]), size, R.M_FLAT, (albedo,) * 3, 0)
    return b.build(FLAT_ROAD, np.zeros(6), camera_height, lighting, "driving")


def static_copy(scene):
    scene.motion[:, 4] = 0.0
    scene.moving[:] = False
    scene.ego_motion[4:] = 0.0
    scene.ego_shake[:] = 0.0
    scene.ego_bob[:] = 0.0
    return scene


# -- renderer -------------------------------------------------------------------------------------
def test_plane_renders_its_exact_depth():
    # A wall 7 m ahead and the ground: z-depth is 7 m where the wall is nearer, f*h/(v-cy) on the ground.
    scene = box_scene([(7.0 + 0.5, 0.0, 0.0, (0.5, 40.0, 20.0), 0.5)])
    eng = SequenceEngine(small(), 0, 0, 1, scene=scene)
    view = eng.camera.render(0.1)
    K = eng.K
    v = np.arange(H, dtype=np.float64)[:, None]
    with np.errstate(divide="ignore"):
        ground = np.where(v > K[1, 2], K[1, 1] * 1.6 / (v - K[1, 2]), np.inf)
    expected = np.minimum(7.0, ground) * np.ones((1, W))
    np.testing.assert_allclose(view.depth, expected, rtol=1e-5)
    assert (view.prim == R.GROUND).sum() == (ground < 7.0).sum() * W


def test_sky_is_invalid_in_gt_and_instances_are_consistent():
    cfg = small()
    eng = SequenceEngine(cfg, 0, 0, 1, scene=box_scene([(20.0, 0.0, 0.0, (1.0, 2.0, 1.0), 0.5)]))
    s = eng.sample(0)
    depth = eng.camera.render(s.timestamp_us * 1e-6).depth
    sky = np.isinf(depth)
    assert sky[0].all() and (s.gt[sky] == 0).all()
    assert (s.gt[depth <= cfg.gt_max_depth_m] > 0).all() and (s.gt[depth > cfg.gt_max_depth_m] == 0).all()
    assert set(np.unique(s.instance)) == {0, 1}  # ground/sky and the one box
    np.testing.assert_allclose(s.gt[s.instance == 1], 19.0, atol=1e-4)  # the front face, fronto-parallel


def test_camera_cast_matches_brute_force_on_a_generated_scene():
    # The bounding-box culling must not change a single pixel.
    cfg = small()
    eng = SequenceEngine(cfg, 3, 0, 2)
    cam, sc = eng.camera, eng.scene
    T = cam.pose(0.25)
    poses = sc.poses(np.array([0.25]))
    full = np.tile([0, W - 1, 0, H - 1], (len(sc.prim_type), 1))
    out = []
    for boxes in (cam._bboxes(T, poses), full):
        d, p = np.empty((H, W)), np.empty((H, W), np.int64)
        R.cast_camera(np.ascontiguousarray(T[:3, 3]), np.ascontiguousarray(T[:3, :3]), cam.Kinv, H, W, boxes,
                      sc.prim_type, sc.prim_obj, sc.prim_off, sc.prim_size, poses, sc.road, d, p)
        out.append((d, p))
    np.testing.assert_array_equal(out[0][1], out[1][1])
    np.testing.assert_array_equal(out[0][0], out[1][0])


def test_compiling_the_kernels_ahead_leaves_every_sample_as_it_was():
    # `eventdc demo` runs compile_kernels in a second process; even in the same engine it must not
    # draw from the sample's random streams or change the scene.
    cfg = small(width=64, height=32)
    plain = SequenceEngine(cfg, 3, 0, 2).sample(1)
    warmed = SequenceEngine(cfg, 3, 0, 2)
    warmed.compile_kernels()
    again = warmed.sample(1)
    for field in ("rgb", "sparse", "gt", "motion", "instance", "lidar_motion"):
        np.testing.assert_array_equal(getattr(again, field), getattr(plain, field), err_msg=field)
    np.testing.assert_array_equal(again.events.t, plain.events.t)
    np.testing.assert_array_equal(again.events.x, plain.events.x)


# -- RGB ------------------------------------------------------------------------------------------
def test_blur_width_of_a_moving_edge_is_image_velocity_times_exposure():
    # A bright box 4 m ahead moving right at 25 m/s in front of a dark wall: f*v/z px/s for E seconds.
    z, v, exposure = 4.0, 25.0, 45000
    t_img = 0.2  # the box is centred on the optical axis then
    scene = box_scene([(z + 0.05, v * t_img, -v, (0.05, 1.5, 3.0), 0.8), (40.0, 0.0, 0.0, (0.5, 60.0, 30.0), 0.05)])
    cfg = small(exposure_us=exposure, read_noise_e=0.0, full_well_e=1e12, max_renders=200)
    eng = SequenceEngine(cfg, 0, 0, 1, scene=scene)
    s = eng.sample(0)
    assert s.timestamp_us == t_img * 1e6
    lin = (s.rgb[H // 4, :, 1].astype(np.float64) / 255.0) ** cfg.gamma
    dark, bright = np.median(lin[:10]), np.median(lin[W // 2 - 3:W // 2 + 3])
    frac = (lin - dark) / (bright - dark)
    right = frac[W // 2:]  # the leading edge: a linear ramp from 1 (covered all the exposure) to 0

    def crossing(level):
        i = int(np.argmax(right < level))
        return i - 1 + (right[i - 1] - level) / (right[i - 1] - right[i])

    width_10_90 = crossing(0.1) - crossing(0.9)
    expected = eng.K[0, 0] * v / z * exposure * 1e-6
    assert expected > 15
    assert width_10_90 == pytest.approx(0.8 * expected, abs=1.0)


def test_motion_blur_off_gives_a_sharp_edge_and_leaves_the_other_sensors_unchanged():
    z, v, exposure = 4.0, 25.0, 45000
    scene = box_scene([(z + 0.05, v * 0.2, -v, (0.05, 1.5, 3.0), 0.8), (40.0, 0.0, 0.0, (0.5, 60.0, 30.0), 0.05)])
    common = dict(exposure_us=exposure, read_noise_e=0.0, full_well_e=1e12, max_renders=200)
    blurred = SequenceEngine(small(**common), 0, 0, 1, scene=scene).sample(0)
    sharp = SequenceEngine(small(**common, motion_blur=False), 0, 0, 1, scene=scene).sample(0)
    lin = (sharp.rgb[H // 4, :, 1].astype(np.float64) / 255.0) ** 2.2
    frac = (lin - np.median(lin[:10])) / (np.median(lin[W // 2 - 3:W // 2 + 3]) - np.median(lin[:10]))
    ramp = np.count_nonzero((frac[W // 2:] > 0.1) & (frac[W // 2:] < 0.9))
    assert ramp <= 1  # the blurred edge of the same box is > 15 px wide (test above)
    assert not np.array_equal(blurred.rgb, sharp.rgb)
    for name in ("sparse", "gt", "motion", "instance"):
        np.testing.assert_array_equal(getattr(blurred, name), getattr(sharp, name))
    assert blurred.events == sharp.events and len(sharp.events) > 0


def test_hat_weights_integrate_linear_functions_exactly():
    t = np.array([0.0, 1.0, 2.5, 3.0, 5.0])
    w = hat_weights(t, 0.5, 4.0)
    assert w.sum() == pytest.approx(1.0)
    f = 3 * t + 1
    assert (w * f).sum() == pytest.approx(3 * (0.5 + 4.0) / 2 + 1)


# -- events ---------------------------------------------------------------------------------------
def test_static_scene_and_camera_without_noise_give_no_events():
    cfg = small(event_preset="ideal", lighting="day", ego_mode="driving")
    scene = static_copy(make_scene(cfg, 5, 0, 1.0))
    s = SequenceEngine(cfg, 5, 0, 1, scene=scene).sample(0)
    assert len(s.events) == 0
    assert s.stats["renders"] >= 3


def test_ego_motion_gives_events_on_edges_and_none_on_sky():
    cfg = small(event_preset="ideal", lighting="day", ego_mode="driving", turn_probability=0.0)
    scene = make_scene(cfg, 11, 0, 1.0)
    scene.motion[:, 4] = 0.0
    scene.moving[:] = False
    scene.ego_motion[4] = 15.0  # straight ahead at 15 m/s, no rotation
    eng = SequenceEngine(cfg, 11, 0, 1, scene=scene)
    s = eng.sample(0)
    assert len(s.events) > 500
    counts = np.zeros((H, W))
    np.add.at(counts, (s.events.y, s.events.x), 1)
    sky = np.isinf(eng.camera.render(s.timestamp_us * 1e-6).depth).astype(np.uint8)
    sky = cv2.erode(sky, np.ones((7, 7), np.uint8)).astype(bool)  # 3 px clear of moving edges
    assert sky.sum() > 0.05 * H * W
    assert counts[sky].sum() == 0
    # Edges fire: the strongest-gradient fifth of the scene's pixels has > 2x the event rate of the weaker half.
    grey = cv2.cvtColor(s.rgb, cv2.COLOR_RGB2GRAY).astype(np.float32)
    grad = np.hypot(cv2.Sobel(grey, cv2.CV_32F, 1, 0), cv2.Sobel(grey, cv2.CV_32F, 0, 1))[~sky]
    c = counts[~sky]
    assert c[grad >= np.quantile(grad, 0.8)].mean() > 2.0 * c[grad <= np.quantile(grad, 0.5)].mean()


def test_events_lie_in_the_window_and_are_time_ordered():
    cfg = small(ego_mode="handheld")
    s = SequenceEngine(cfg, 2, 0, 1).sample(0)
    w = cfg.event_window_us
    assert len(s.events) > 0
    assert s.events.t.min() >= s.timestamp_us - w and s.events.t.max() <= s.timestamp_us + w
    assert (np.diff(s.events.t) >= 0).all()


# -- LiDAR ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("model,count", [("os1-128", 128), ("hdl-64e", 64), ("vlp-16", 16)])
def test_lidar_tables(model, count):
    table = LIDAR_MODELS[model]
    assert len(table) == count and (np.diff(table) < 0).all()
    assert {"os1-128": (22.5, -22.5), "hdl-64e": (2.0, -24.33), "vlp-16": (15.0, -15.0)}[model] == \
        pytest.approx((table[0], table[-1]))


def test_static_lidar_lands_on_gt_depth_within_the_noise():
    # LiDAR at the camera centre (no parallax: the camera sees every return); latency is harmless here.
    sigma = 0.05
    cfg = small(lidar_range_sigma_m=sigma, lidar_latency_us=30000, lidar_dropout=0.0, ego_mode="driving",
                lidar_height_m=0.0, lidar_forward_m=0.0)
    eng = SequenceEngine(cfg, 7, 0, 1, scene=static_copy(make_scene(cfg, 7, 0, 1.0)))
    s = eng.sample(0)
    scan = eng.lidar.scan(s.timestamp_us, np.random.default_rng(0))
    u, v, z = project_to_pixels(scan.points_cam, eng.K)
    ui, vi = np.floor(u + 0.5).astype(int), np.floor(v + 0.5).astype(int)
    inside = (z > 0) & (ui >= 0) & (ui < W) & (vi >= 0) & (vi < H)
    assert inside.sum() > 1000
    # Exact GT along each return's own camera ray (z-depth): the returns sit on it within the noise.
    sc, T = eng.scene, eng.camera.pose(s.timestamp_us * 1e-6)
    rays = np.c_[u, v, np.ones_like(u)][inside] @ np.linalg.inv(eng.K).T @ T[:3, :3].T
    depth = np.empty(len(rays))
    prim = np.empty(len(rays), np.int64)
    R.cast_rays(np.ascontiguousarray(T[:3, 3]), np.ascontiguousarray(rays), 0, sc.prim_type, sc.prim_obj,
                sc.prim_off, sc.prim_size, sc.poses(np.array([s.timestamp_us * 1e-6])), sc.road, depth, prim)
    resid = z[inside] - depth
    assert np.abs(resid).max() < 5.0 * sigma  # 30k Gaussian draws
    assert 0.8 * sigma < resid.std() < 1.2 * sigma and abs(resid.mean()) < 0.1 * sigma
    np.testing.assert_array_equal(prim, scan.prim[inside])
    # And the GT image agrees where it is locally flat (pixel rounding costs < 5 cm there), except for
    # returns from things thinner than a pixel that no pixel centre hits (point-sampled GT).
    lo = cv2.erode(np.where(s.gt > 0, s.gt, np.inf), np.ones((3, 3), np.uint8))
    hi = cv2.dilate(s.gt, np.ones((3, 3), np.uint8))
    flat = inside.copy()
    flat[inside] = (hi - lo)[vi[inside], ui[inside]] < 0.05
    assert flat.sum() > 100
    assert (np.abs(z[flat] - s.gt[vi[flat], ui[flat]]) < 5.0 * sigma + 0.05).mean() > 0.97
    # No motion: each return's surface point is where it was measured, up to the range noise.
    ut, vt, _ = project_to_pixels(scan.true_cam, eng.K)
    assert np.median(np.hypot(ut - u, vt - v)[inside]) < 0.5


def test_lidar_points_on_a_moving_object_lag_by_velocity_times_latency():
    # Box at 10 m moving right at 10 m/s, static camera, sweep 50 ms before the image.
    z, v, latency = 10.0, 10.0, 50000
    scene = box_scene([(z + 0.1, 3.0, -v, (0.1, 2.0, 2.0), 0.5), (60.0, 0.0, 0.0, (0.5, 80.0, 30.0), 0.3)])
    cfg = small(lidar_latency_us=latency, lidar_range_sigma_m=0.0, lidar_dropout=0.0, lidar_columns=4096,
                lidar_model="os1-128")
    eng = SequenceEngine(cfg, 0, 0, 1, scene=scene)
    t_img = frame_time_us(cfg, 0)
    scan = eng.lidar.scan(t_img, np.random.default_rng(0))
    on_box = scan.prim == 0
    u, _, _ = project_to_pixels(scan.points_cam[on_box], eng.K)
    f = eng.K[0, 0]
    # Where the box's left face is at the image instant (GT), and where each column saw it.
    gt_view = eng.camera.render(t_img * 1e-6)
    gt_left = np.flatnonzero((gt_view.prim == 0).any(0))[0] - 0.5
    dt = (t_img - scan.time_us[on_box]) * 1e-6
    predicted_shift = f * v * dt / z
    left_seen = u.min()
    i = np.argmin(u)
    assert predicted_shift[i] == pytest.approx(f * v * latency * 1e-6 / z, rel=0.15)  # latency dominates
    assert left_seen == pytest.approx(gt_left - predicted_shift[i], abs=1.0)
    # The engine's own ground truth of the misalignment agrees with the closed form.
    ut, _, _ = project_to_pixels(scan.true_cam[on_box], eng.K)
    np.testing.assert_allclose(ut - u, predicted_shift, rtol=0.03, atol=0.02)


def test_sweep_times_from_the_sparse_image_match_the_engine_column_instants():
    # The reader's sweep model (geometry.sweep_times, from pixel, depth, K and the extrinsic) against the
    # engine's own column instant of each return, with the LiDAR offset from the camera (parallax) and
    # ego motion; the bound is half a pixel of azimuth plus half a column of the sweep.
    cfg = small(lidar_latency_us=20000, lidar_dropout=0.0)
    eng = SequenceEngine(cfg, 3, 0, 1)
    t_img = frame_time_us(cfg, 0)
    scan = eng.lidar.scan(t_img, np.random.default_rng(0))
    sparse = project_points(scan.points_cam, eng.K, H, W)
    truth = project_points(scan.points_cam, eng.K, H, W, values=(scan.time_us - t_img) * 1e-6)
    got = sweep_times(sparse, eng.K, eng.lidar.T_cl, cfg.lidar_rate_hz, cfg.lidar_latency_us)
    has = sparse > 0
    assert has.sum() > 500 and (got[~has] == 0).all()
    rate = cfg.lidar_rate_hz
    bound = math.atan(0.5 / eng.K[0, 0]) / (2 * math.pi * rate) + 0.5 / (cfg.lidar_columns * rate)
    assert np.abs(got[has] - truth[has]).max() <= bound
    # A 90 degree image is a quarter of the 100 ms sweep, centred on the instant 20 ms before the image.
    assert truth[has].min() == pytest.approx(-0.0325, abs=1e-3) and truth[has].max() == pytest.approx(-0.0075, abs=1e-3)


def test_beam_subset_keeps_every_kth_beam():
    cfg = small(lidar_model="os1-128", lidar_beams_keep=16)
    eng = SequenceEngine(cfg, 0, 0, 1)
    np.testing.assert_array_equal(eng.lidar.beams, np.arange(0, 128, 8))
    scan = eng.lidar.scan(frame_time_us(cfg, 0), np.random.default_rng(0))
    assert set(np.unique(scan.beam)) <= set(range(0, 128, 8))


# -- whole samples ----------------------------------------------------------------------------------
def test_sample_is_deterministic_and_depends_on_the_seed():
    cfg = small()
    a = SequenceEngine(cfg, 4, 1, 2).sample(1)
    b = SequenceEngine(cfg, 4, 1, 2).sample(1)
    c = SequenceEngine(cfg, 5, 1, 2).sample(1)
    for name in ("rgb", "sparse", "gt", "motion", "instance"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.events == b.events
    assert not np.array_equal(a.gt, c.gt)


def test_motion_mask_marks_moving_bodies_only():
    scene = box_scene([(8.0, 2.0, -3.0, (0.3, 1.0, 1.0), 0.5), (12.0, -2.0, 0.0, (0.3, 1.0, 1.0), 0.5)])
    s = SequenceEngine(small(), 0, 0, 1, scene=scene).sample(0)
    assert s.motion.dtype == np.uint8 and set(np.unique(s.motion)) == {0, 255}
    assert (s.instance[s.motion > 0] == 1).all() and (s.motion[s.instance == 2] == 0).all()
    assert s.stats["dynamic_fraction"] == pytest.approx((s.motion > 0).mean())


@pytest.mark.parametrize("lighting", ["day", "dusk", "night"])
def test_lighting_presets_order_brightness(lighting):
    # Without the zoom blur, which brightens gamma-encoded images a little (a linear blur, then a concave curve).
    cfg = small(lighting=lighting, ego_mode="driving", radial_blur_strength=0.0)
    s = SequenceEngine(cfg, 1, 0, 1).sample(0)
    mean = s.rgb.mean()
    assert {"day": 60 < mean < 200, "dusk": 25 < mean < 150, "night": 2 < mean < 90}[lighting]


def test_preset_and_override_errors():
    with pytest.raises(EventDCError, match="unknown preset 'fulsyn'"):
        make_config("fulsyn")
    with pytest.raises(EventDCError, match="unknown key 'widht'.*width"):
        make_config("fullsyn-cpu", ["widht=3"])
    with pytest.raises(EventDCError, match="expected a int"):
        make_config("fullsyn-cpu", ["width=abc"])
    with pytest.raises(EventDCError, match="lidar_model"):
        make_config("fullsyn-cpu", ["lidar_model=hdl-32"])
    with pytest.raises(EventDCError, match="overlap"):
        make_config("fullsyn-cpu", ["frame_rate_hz=50"])
    assert make_config("real-like").lidar_beams_keep == 16
    assert (make_config("fullsyn").width, make_config("fullsyn").height) == (512, 256)
    assert intrinsics(512, 256, 90.0)[0, 0] == pytest.approx(256.0)


def test_every_config_key_is_documented():
    from dataclasses import fields
    from pathlib import Path

    from eventdc.synth.config import SynthConfig

    doc = (Path(__file__).resolve().parents[1] / "docs" / "synth.md").read_text()
    missing = [f.name for f in fields(SynthConfig) if f"`{f.name}`" not in doc]
    assert not missing, f"undocumented keys in docs/synth.md: {missing}"


def test_event_camera_baseline_shifts_the_view_by_disparity():
    # A wall edge at 8 m seen by an event camera 0.4 m to the right: f * b / z px to the left.
    z, b = 8.0, 0.4
    scene = box_scene([(z + 0.5, 6.0, 0.0, (0.5, 6.0, 10.0), 0.6)])  # wall on the left half, edge at y=0
    eng = SequenceEngine(small(event_baseline_m=b), 0, 0, 1, scene=scene)
    assert eng.event_view is not None
    np.testing.assert_allclose(eng.extrinsics["events_from_camera"][:3, 3], [-b, 0, 0])
    rgb_edge = np.flatnonzero(np.isinf(eng.camera.render(0.2).depth[5]))[0]  # first sky pixel right of the wall
    ev_edge = np.flatnonzero(np.isinf(eng.event_view.render(0.2).depth[5]))[0]
    assert rgb_edge - ev_edge == pytest.approx(eng.K[0, 0] * b / z, abs=1.0)


def test_lidar_drops_more_returns_on_dark_surfaces():
    counts = {}
    for albedo in (0.5, 0.01):
        scene = box_scene([(15.0, 0.0, 0.0, (0.5, 30.0, 15.0), albedo)])
        eng = SequenceEngine(small(lidar_dropout=0.0), 0, 0, 1, scene=scene)
        scan = eng.lidar.scan(frame_time_us(eng.cfg, 0), np.random.default_rng(0))
        counts[albedo] = int((scan.prim == 0).sum())
    assert counts[0.01] == pytest.approx((1 - 0.6 * 0.8) * counts[0.5], rel=0.05)  # albedo 0.01: +48 % dropout


def test_albedo_is_never_negative_for_any_material(rng):
    # Strong texture noise once drove foliage albedo below 0 (and the event log to NaN); the first
    # point is a deep minimum of the foliage noise for this seed (found by search, fbm = -0.43).
    pts = np.vstack([[[49.037807562715784, 42.40097449568451, 16.006209731591852]], rng.uniform(-50, 50, (300, 3))])
    for mat in range(R.M_FLAT + 1):
        for night in (0.0, 1.0):
            for p in pts:  # also inside a primitive of half sizes 1 (the road users' patterns), at any odometer
                out = R._albedo(mat, np.array([0.9, 0.9, 0.9]), 12345, p[0], p[1], p[2], 0.0, 0.0, 1.0, 0.0, night)
                assert min(out) >= 0.0, (mat, out)
                out = R._albedo(mat, np.array([0.9, 0.9, 0.9]), 12345, *p, 0.0, 1.0, 0.0, 0.0, night, 1.0,
                                *(p / 60), 1.0, 1.0, 1.0, p[1])
                assert min(out) >= 0.0, (mat, out)


def test_the_ego_camera_never_enters_a_body():
    # Leading vehicles never slower than the ego, crossing bodies clear of its lane when it passes,
    # pedestrians beside a walking ego: a camera inside a box would see through its faces.
    cfg = make_config("fullsyn-cpu")
    for seed in range(40):  # 8 s sequences: before the fix, 9 of these 40 ran into a body
        sc = make_scene(cfg, seed, 0, 8.0)
        for t in np.linspace(0.0, 8.0, 21):
            cam = sc.camera_pose(np.array([t]))[0][:3, 3]
            pose = sc.poses(np.array([t]))[0][sc.prim_obj]
            r = cam - pose[:, :3]
            c, s = pose[:, 3], pose[:, 4]
            local = np.c_[c * r[:, 0] + s * r[:, 1], -s * r[:, 0] + c * r[:, 1], r[:, 2]] - sc.prim_off
            size = sc.prim_size + 0.2
            in_box = (np.abs(local) < size).all(1)
            in_cyl = (local[:, 0] ** 2 + local[:, 1] ** 2 < size[:, 0] ** 2) & (np.abs(local[:, 2]) < size[:, 2])
            in_sph = (local ** 2).sum(1) < size[:, 0] ** 2
            inside = np.where(sc.prim_type == R.BOX, in_box, np.where(sc.prim_type == R.CYLINDER, in_cyl, in_sph))
            assert not inside.any(), (seed, t, [sc.labels[sc.prim_obj[i]] for i in np.flatnonzero(inside)])


@pytest.mark.parametrize("deskew", [False, True])
def test_deskew_removes_the_ego_motion_part_of_the_misalignment(deskew):
    cfg = small(lidar_deskew=deskew, lidar_range_sigma_m=0.0, lidar_latency_us=20000, ego_mode="handheld")
    scene = make_scene(cfg, 9, 0, 1.0)
    scene.motion[:, 4] = 0.0  # static world, shaking and walking ego
    scene.moving[:] = False
    eng = SequenceEngine(cfg, 9, 0, 1, scene=scene)
    scan = eng.lidar.scan(frame_time_us(cfg, 0), np.random.default_rng(0))
    u, v, z = project_to_pixels(scan.points_cam, eng.K)
    ut, vt, _ = project_to_pixels(scan.true_cam, eng.K)
    inside = (z > 0) & (u > 0) & (u < W - 1) & (v > 0) & (v < H - 1)
    shift = np.hypot(u - ut, v - vt)[inside]
    if deskew:
        assert shift.max() < 1e-6
    else:
        assert np.median(shift) > 0.2


def test_wheel_and_ring_render_their_exact_depth():
    # A ring (a wheel with a hole) facing the camera on its axis 10 m ahead, a wall at 20 m behind it.
    b = SceneBuilder()
    wall = b.body("building", 20.5, 0.0, 0.0)
    b.prim(wall, R.BOX, (0, 0, 10), (0.5, 60, 10), R.M_FLAT, (0.5,) * 3, 0)
    ring = b.body("ring", 10.0, 0.0, math.pi / 2)  # its y axis along the camera's view
    b.prim(ring, R.WHEEL, (0, 0, 1.6), (1.0, 0.05, 0.5), R.M_FLAT, (0.5,) * 3, 0)
    eng = SequenceEngine(small(), 0, 0, 1, scene=b.build(FLAT_ROAD, np.zeros(6), 1.6, "day", "driving"))
    depth = eng.camera.render(0.1).depth
    K = eng.K
    vs, us = np.mgrid[0:H, 0:W]
    r_near = np.hypot(us - K[0, 2], vs - K[1, 2]) * (10.0 - 0.05) / K[0, 0]  # radius in the ring's front face
    annulus, hole = (r_near > 0.55) & (r_near < 0.95), r_near < 0.45
    assert annulus.sum() > 50 and hole.sum() > 10
    np.testing.assert_allclose(depth[annulus], 9.95, rtol=1e-5)
    np.testing.assert_allclose(depth[hole], 20.0, rtol=1e-5)  # through the hole: the wall


def test_returns_on_a_moving_object_that_land_off_it_match_the_shift():
    # Box 4 m wide at 10 m moving right at 10 m/s, sweep 50 ms early: its returns shift f*v*dt/z px,
    # so about shift / width of them land beside the box at the image instant.
    z, v, latency, half = 10.0, 10.0, 50000, 2.0
    scene = box_scene([(z + 0.1, 3.0, -v, (0.1, half, 2.0), 0.5), (60.0, 0.0, 0.0, (0.5, 80.0, 30.0), 0.3)])
    cfg = small(lidar_latency_us=latency, lidar_range_sigma_m=0.0, lidar_dropout=0.0, lidar_model="os1-128")
    eng = SequenceEngine(cfg, 0, 0, 1, scene=scene)
    st = eng.sample(0).stats
    f = eng.K[0, 0]
    shift_px, width_px = f * v * latency * 1e-6 / z, f * 2 * half / z
    assert st["lidar_moving_points"] > 200
    assert st["lidar_moving_off"] / st["lidar_moving_points"] == pytest.approx(shift_px / width_px, abs=0.04)
    # The wall's returns are off only in the band of shift_px the box has moved in front of since.
    assert st["lidar_static_off"] / st["lidar_static_points"] < 2 * shift_px / W


def test_event_coverage_counts_pixels_and_events_per_region():
    from eventdc.events.stream import EventStream
    from eventdc.synth.engine import event_coverage

    moving = np.zeros((4, 6), bool)
    moving[1:3, 1:3] = True  # 4 pixels
    gt = np.ones((4, 6), np.float32)
    gt[0] = 0.0  # sky row: neither region
    x, y = np.array([1, 1, 2, 4, 5, 0]), np.array([1, 1, 2, 3, 3, 0])  # 3 on moving (2 px), 2 static, 1 sky
    ev = EventStream.from_arrays(x, y, np.arange(6), np.ones(6), 6, 4)
    assert event_coverage(ev, moving, gt) == {"moving_px": 4, "moving_px_fired": 2, "moving_events": 3,
                                              "static_px": 14, "static_px_fired": 2, "static_events": 2}


def test_lidar_motion_is_each_landing_points_image_motion_to_the_image_instant():
    from types import SimpleNamespace

    from eventdc.synth.engine import lidar_motion

    K = np.array([[100.0, 0, 10.0], [0, 100.0, 8.0], [0, 0, 1]])
    # Two returns on one pixel (the nearer one wins it, with its own motion) and one alone.
    points = np.array([[0.0, 0.0, 10.0], [0.0, 0.0, 20.0], [0.4, 0.2, 5.0]])
    true = np.array([[0.3, 0.0, 10.0], [0.0, 0.0, 20.0], [0.4, 0.1, 5.0]])  # +3 px in x; 0; -2 px in y
    motion = lidar_motion(SimpleNamespace(points_cam=points, true_cam=true), K, (16, 20))
    assert motion.shape == (16, 20, 2)
    np.testing.assert_allclose(motion[8, 10], [3.0, 0.0], atol=1e-5)
    np.testing.assert_allclose(motion[12, 18], [0.0, -2.0], atol=1e-5)  # lands at u = 10 + 8, v = 8 + 4
    assert np.count_nonzero(np.abs(motion).sum(-1)) == 2
