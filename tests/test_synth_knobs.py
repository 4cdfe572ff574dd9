"""The data-engine knobs of the robustness benchmark: event noise and threshold mismatch, extrinsic
miscalibration, texture contrast, and the static scene made of existing keys."""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest

from eventdc.errors import EventDCError
from eventdc.geometry import project_to_pixels
from eventdc.synth import render as R
from eventdc.synth.config import LATER_KEYS, SynthConfig, make_config
from eventdc.synth.dataset import generator_params
from eventdc.synth.engine import SequenceEngine, frame_time_us
from eventdc.synth.sensors import EventCamera, calibration_error, event_config
from test_synth import H, W, box_scene, small

# A static scene seen by a static camera, from config keys only (what the benchmark's "static" point uses).
STATIC = dict(lighting="day", ego_mode="driving", ego_speed_max_mps=0, object_speed_max_mps=0,
              pedestrians_per_100m=0, cyclists_per_100m=0)


def test_folder_parameters_hold_every_key_except_later_ones_at_their_default():
    cfg = make_config("fullsyn-cpu")
    params = generator_params("fullsyn-cpu", cfg, 0, 3, 2)
    # Folders written before a later key still resume: it is left out at its default.
    assert set(params["config"]) == {f.name for f in fields(SynthConfig)} - set(LATER_KEYS)
    defaults = SynthConfig()
    assert all(getattr(defaults, k) == v for k, v in LATER_KEYS.items())
    changed = make_config("fullsyn-cpu", {"texture_contrast": 0.5, "lidar_calib_rot_deg": 1.0})
    saved = changed.to_dict()
    assert saved["texture_contrast"] == 0.5 and saved["lidar_calib_rot_deg"] == 1.0
    assert make_config("fullsyn-cpu", saved) == changed


@pytest.mark.parametrize("override", ["texture_contrast=-0.1", "lidar_calib_rot_deg=60", "event_shot_noise_hz=nan"])
def test_bad_knob_values_are_refused(override):
    with pytest.raises(EventDCError, match=override.split("=")[0]):
        make_config("fullsyn-cpu", [override])


def test_static_scene_from_config_keys_gives_no_events_and_no_motion():
    s = SequenceEngine(small(**STATIC), 0, 0, 1).sample(0)
    assert len(s.events) == 0  # the clean preset has no noise events; nothing moves
    assert s.motion.max() == 0
    assert np.count_nonzero(s.sparse) > 0


def test_noise_rate_adds_events_linearly_on_a_static_scene():
    counts = {}
    for hz in (0.0, 20.0, 40.0):
        counts[hz] = len(SequenceEngine(small(**STATIC, event_shot_noise_hz=hz), 0, 0, 1).sample(0).events)
    window_s = 2 * make_config("fullsyn-cpu").event_window_us * 1e-6
    expected = W * H * 20.0 * window_s  # one Bernoulli(rate * dt) draw per pixel and render step
    assert counts[0.0] == 0
    assert counts[20.0] == pytest.approx(expected, rel=0.05)
    assert counts[40.0] == pytest.approx(2 * counts[20.0], rel=0.05)


def test_threshold_mismatch_override_sets_the_per_pixel_threshold_spread():
    base = event_config(make_config("fullsyn-cpu"), "day")
    assert base == event_config(make_config("fullsyn-cpu", ["event_threshold_sigma=-1"]), "day")  # preset's
    cfg = small(event_threshold_sigma=0.1, event_shot_noise_hz=3.0)
    night = event_config(cfg, "night")
    assert (night.sigma, night.shot_noise_hz, night.jitter) == (0.1, 5.0, 0.05)  # night still adds its noise
    eng = SequenceEngine(cfg, 0, 0, 1, scene=box_scene([(10.0, 0.0, 0.0, (0.5, 5.0, 3.0), 0.5)]))
    thresholds = EventCamera(eng.camera, cfg, "day", seed=1).sim._cp
    assert thresholds.std() == pytest.approx(0.1, rel=0.05)
    assert thresholds.mean() == pytest.approx(base.pos_threshold, abs=0.01)


def _shifted(**calib):
    """The same LiDAR scan (same noise draws) of a wall 40 m ahead without and with a calibration error:
    both engines, both scans, and the returns' pixels (u0, v0, z0 calibrated; u1, v1 miscalibrated)."""
    scene = box_scene([(40.5, 0.0, 0.0, (0.5, 60.0, 30.0), 0.5)])
    engines, scans = [], []
    for kw in ({}, calib):
        eng = SequenceEngine(small(lidar_range_sigma_m=0.0, **kw), 0, 0, 1, scene=scene)
        engines.append(eng)
        scans.append(eng.lidar.scan(frame_time_us(eng.cfg, 0), np.random.default_rng(0)))
    u0, v0, z0 = project_to_pixels(scans[0].points_cam, engines[0].K)
    u1, v1, _ = project_to_pixels(scans[1].points_cam, engines[0].K)
    return engines, scans, (u0, v0, z0, u1, v1)


@pytest.mark.parametrize("deskew", [False, True])
def test_calibration_rotation_moves_the_centre_by_f_tan_r(deskew):
    r = 1.5
    (eng0, eng1), (good, bad), (u0, v0, z0, u1, v1) = _shifted(lidar_calib_rot_deg=r, lidar_deskew=deskew)
    K = eng0.K
    centre = (np.abs(u0 - K[0, 2]) < 2) & (np.abs(v0 - K[1, 2]) < 2) & (z0 > 0)
    assert centre.sum() > 3
    np.testing.assert_allclose(u1[centre] - u0[centre], K[0, 0] * math.tan(math.radians(r)), atol=0.05)
    np.testing.assert_allclose(v1[centre], v0[centre], atol=0.05)
    np.testing.assert_allclose(bad.true_cam, good.true_cam)  # the surface (and GT) did not move
    # calib.yaml holds the extrinsic the pipeline used: the true one with the error applied.
    np.testing.assert_allclose(eng1.extrinsics["camera_from_lidar"],
                               calibration_error(r, 0.0) @ eng0.extrinsics["camera_from_lidar"], atol=1e-12)
    assert calibration_error(0.0, 0.0) is None  # the default path is untouched (same bytes)


def test_calibration_translation_shifts_by_f_t_over_z():
    t = 0.2
    (eng0, _), _, (u0, _, z0, u1, _) = _shifted(lidar_calib_trans_m=t)
    front = z0 > 1
    np.testing.assert_allclose(u1[front] - u0[front], eng0.K[0, 0] * t / z0[front], rtol=1e-6)


def test_texture_zero_makes_every_material_flat(rng):
    # Body-frame points, and the same points inside a primitive of half sizes 1 (the road users'
    # patterns live in primitive coordinates), with the odometer anywhere.
    pts = rng.uniform(-50, 50, (200, 3))
    colour = np.array([0.6, 0.5, 0.4])
    for mat in range(R.M_FLAT + 1):
        for normal in ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0)):
            flat = {R._albedo(mat, colour, 99, *p, *normal, 0.0, 1.0, 0.0, *(p / 60), 1.0, 1.0, 1.0, p[0]) for p in pts}
            assert len(flat) == 1, (mat, normal)
            textured = {R._albedo(mat, colour, 99, *p, *normal, 0.0, 1.0, 1.0, *(p / 60), 1.0, 1.0, 1.0, p[0])
                        for p in pts}
            assert mat in (R.M_FLAT, R.M_LAMP, R.M_TAILLIGHT) or len(textured) > 100, mat
    road = np.array([0.0, 7.0, 3.5, 3.3, 0.15, 5.0])
    for lat in (0.0, 8.0, 20.0):  # road, sidewalk, verge: one colour each
        flat = {R._ground_albedo(s, lat + d, road, 0.0, 0.0) for s in rng.uniform(0, 50, 50) for d in (-0.4, 0.4)}
        assert len(flat) == 1, lat


def test_low_texture_scene_gives_fewer_events_under_the_same_motion():
    counts = [len(SequenceEngine(small(lighting="day", ego_mode="driving", texture_contrast=c), 0, 0, 1).sample(0).events)
              for c in (1.0, 0.0)]
    assert counts[1] < 0.5 * counts[0]


# -- zoom blur and event window -------------------------------------------------------------------
def _driving_scene(cfg, speed):
    """A generated street scene with the ego driving straight at ``speed`` (m/s)."""
    from eventdc.synth.scene import make_scene

    scene = make_scene(cfg, 11, 0, 1.0)
    scene.ego_motion[4], scene.ego_motion[5] = speed, 0.0
    return scene


def test_zoom_blur_strength_is_drawn_per_sample_and_scaled_by_ego_speed():
    from eventdc.synth.engine import zoom_blur_strength

    cfg = make_config("fullsyn-cpu")
    lo, hi, ref = cfg.radial_blur_min, cfg.radial_blur_strength, cfg.radial_blur_ref_speed_mps
    assert (lo, hi, ref) == (0.02, 0.1, 10.0) and make_config("fullsyn").radial_blur_strength == 0.1
    assert make_config("real-like").radial_blur_strength == 0.0
    for speed, factor in ((25.0, 1.0), (10.0, 1.0), (4.0, 0.4), (0.0, 0.0)):
        scene = _driving_scene(cfg, speed)
        values = np.array([zoom_blur_strength(cfg, scene, 3, 1, f) for f in range(200)])
        np.testing.assert_array_equal(values, [zoom_blur_strength(cfg, scene, 3, 1, f) for f in range(200)])
        assert (values >= lo * factor - 1e-12).all() and (values <= hi * factor + 1e-12).all()
        if factor:  # uniform over the range: its mean and spread
            assert values.mean() == pytest.approx((lo + hi) / 2 * factor, rel=0.08)
            assert values.std() == pytest.approx((hi - lo) / math.sqrt(12) * factor, rel=0.15)
    fixed = make_config("fullsyn-cpu", ["radial_blur_min=0.05", "radial_blur_strength=0.05", "radial_blur_ref_speed_mps=0"])
    assert zoom_blur_strength(fixed, _driving_scene(fixed, 1.0), 0, 0, 0) == 0.05
    off = make_config("fullsyn-cpu", ["radial_blur_strength=0"])  # radial_blur_min is capped: off
    assert zoom_blur_strength(off, _driving_scene(off, 25.0), 0, 0, 0) == 0.0


def test_the_no_blur_twin_is_the_instant_and_the_preset_adds_the_drawn_zoom_blur():
    from eventdc.synth.blur import radial_blur
    from eventdc.synth.engine import _rng
    from eventdc.synth.sensors import exposure_us, rgb_sensor

    rgbs = {}
    for name, extra in (("preset", {}), ("twin", {"radial_blur_strength": 0.0})):
        cfg = small(motion_blur=False, lighting="day", **extra)
        eng = SequenceEngine(cfg, 11, 0, 1, scene=_driving_scene(cfg, 20.0))
        s = eng.sample(0)
        instant = eng.camera.render(s.timestamp_us * 1e-6).radiance
        zoom = s.stats["radial_blur_strength"]
        assert (zoom > 0) == (name == "preset") and zoom <= 0.1
        linear = radial_blur(instant, zoom, cfg.radial_blur_steps) if zoom else instant
        expected = rgb_sensor(linear, "day", exposure_us(cfg, "day"), cfg, _rng(11, 0, 0, 1))
        np.testing.assert_array_equal(s.rgb, expected)
        rgbs[name] = s.rgb
    assert not np.array_equal(rgbs["preset"], rgbs["twin"])


def test_event_window_offsets_and_the_sweep_window():
    from eventdc.synth.config import event_window_offsets

    assert event_window_offsets(make_config("fullsyn-cpu")) == (-15000, 15000)
    sweep = make_config("fullsyn-cpu", ["event_window=sweep"])
    assert event_window_offsets(sweep) == (-22500, 2500)  # 10 ms latency, 45 deg of a 10 Hz turn each side
    assert event_window_offsets(make_config("real-like", ["event_window=sweep"])) == (-19722, 0)  # hfov 70: 9.7 ms
    assert event_window_offsets(make_config("fullsyn-cpu", ["event_window=sweep", "lidar_latency_us=0"])) == (-12500, 12500)
    with pytest.raises(EventDCError, match="event_window"):
        make_config("fullsyn-cpu", ["event_window=centered"])
    with pytest.raises(EventDCError, match="overlap"):
        make_config("fullsyn-cpu", ["event_window=sweep", "frame_rate_hz=50"])
    cfg = small(event_window="sweep", ego_mode="handheld")
    s = SequenceEngine(cfg, 2, 0, 1).sample(0)
    t = s.timestamp_us
    lo, hi = event_window_offsets(cfg)
    assert len(s.events) > 0 and s.events.t.min() >= t + lo and s.events.t.max() <= t + hi
    assert (np.diff(s.events.t) >= 0).all()
    # The window holds the instants of the LiDAR columns that land in the image.
    eng = SequenceEngine(cfg, 2, 0, 1)
    scan = eng.lidar.scan(t, np.random.default_rng(0))
    u, _, z = project_to_pixels(scan.points_cam, eng.K)
    seen = (z > 0) & (u >= -0.5) & (u < W - 0.5)
    assert scan.time_us[seen].min() >= t + lo - 100 and scan.time_us[seen].max() <= t + hi + 100


def test_standing_pedestrians_add_still_pedestrians_to_the_same_scene():
    """standing_pedestrians_per_100m: the scene as without it (every body, primitive and draw), plus
    pedestrians that do not move, on the sidewalks or at the kerb; the motion mask leaves them out."""
    from eventdc.synth.scene import ROAD_HALF_WIDTH, SIDEWALK_WIDTH, make_scene

    cfg = make_config("fullsyn-cpu")
    base = make_scene(cfg, 0, 3, 1.0)
    more = make_scene(make_config("fullsyn-cpu", {"standing_pedestrians_per_100m": 20.0}), 0, 3, 1.0)
    n, p = len(base.labels), len(base.prim_type)
    assert more.labels[:n] == base.labels and np.array_equal(more.motion[:n], base.motion)
    assert np.array_equal(more.prim_obj[:p], base.prim_obj) and np.array_equal(more.prim_seed[:p], base.prim_seed)
    assert more.sun_azimuth == base.sun_azimuth and np.array_equal(more.road, base.road)
    added = more.labels[n:]
    assert len(added) >= 10 and set(added) == {"standing pedestrian"}
    assert not more.moving[n:].any() and (more.motion[n:, 4] == 0).all()
    # On the sidewalks or the kerb: |lateral| between the road edge and the sidewalk's far side. The
    # scene is on a straight road when kappa = 0 (lateral = y); sequence 3 of seed 0 has kappa = 0.
    assert base.kappa == 0
    lateral = np.abs(more.motion[n:, 1])
    assert (lateral >= ROAD_HALF_WIDTH + 0.3 - 1e-9).all() and (lateral <= ROAD_HALF_WIDTH + SIDEWALK_WIDTH).all()
    with pytest.raises(EventDCError, match="standing_pedestrians_per_100m"):
        make_config("fullsyn-cpu", ["standing_pedestrians_per_100m=-1"])


def test_stopped_vehicle_share_stops_oncoming_vehicles_where_they_would_be_mid_sequence():
    """stopped_vehicle_share=1: every oncoming vehicle stands still, facing the same way, at its mid-
    sequence position; every other body and primitive is as without the knob."""
    from eventdc.synth.scene import arc_positions, make_scene

    cfg = make_config("fullsyn-cpu")
    duration = 1.2
    for sequence in range(20):  # a straight road, where the station is the distance along the lane
        base = make_scene(cfg, 0, sequence, duration)
        stopped = make_scene(make_config("fullsyn-cpu", {"stopped_vehicle_share": 1.0}), 0, sequence, duration)
        oncoming = np.array([label == "oncoming vehicle" for label in base.labels])
        if oncoming.any() and base.kappa == 0:
            break
    assert oncoming.any()
    assert [l for l, o in zip(stopped.labels, oncoming) if o] == ["stopped vehicle"] * int(oncoming.sum())
    assert [l for l, o in zip(stopped.labels, oncoming) if not o] == [l for l, o in zip(base.labels, oncoming) if not o]
    assert np.array_equal(stopped.motion[~oncoming], base.motion[~oncoming])
    assert np.array_equal(stopped.prim_seed, base.prim_seed) and np.array_equal(stopped.prim_size, base.prim_size)
    assert (stopped.motion[oncoming, 4] == 0).all() and not stopped.moving[oncoming].any()
    mid = arc_positions(base.motion[oncoming], np.full(int(oncoming.sum()), duration / 2))
    np.testing.assert_allclose(stopped.motion[oncoming, :2], mid[:, :2], atol=1e-6)
    np.testing.assert_allclose(np.cos(stopped.motion[oncoming, 3] - mid[:, 3]), 1.0, atol=1e-3)  # facing its lane
    with pytest.raises(EventDCError, match="stopped_vehicle_share"):
        make_config("fullsyn-cpu", ["stopped_vehicle_share=1.5"])
