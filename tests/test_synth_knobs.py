"""The data-engine knobs of the robustness benchmark: event noise and threshold mismatch, extrinsic
miscalibration, texture contrast, and the static scene made of existing keys."""

from __future__ import annotations

import math

import numpy as np
import pytest

from eventdc.errors import EventDCError
from eventdc.geometry import project_to_pixels
from eventdc.synth import render as R
from eventdc.synth.config import LATER_KEYS, make_config
from eventdc.synth.dataset import generator_params
from eventdc.synth.engine import SequenceEngine, frame_time_us
from eventdc.synth.sensors import EventCamera, calibration_error, event_config
from test_synth import H, W, box_scene, small

# A static scene seen by a static camera, from config keys only (what the benchmark's "static" point uses).
STATIC = dict(lighting="day", ego_mode="driving", ego_speed_max_mps=0, object_speed_max_mps=0,
              pedestrians_per_100m=0, cyclists_per_100m=0)


def test_later_keys_at_default_are_left_out_of_the_folder_parameters():
    cfg = make_config("fullsyn-cpu")
    params = generator_params("fullsyn-cpu", cfg, 0, 3, 2)
    assert not set(LATER_KEYS) & set(params["config"])  # folders written before these keys still resume
    changed = make_config("fullsyn-cpu", {"texture_contrast": 0.5, "lidar_calib_rot_deg": 1.0})
    saved = changed.to_dict()
    assert saved["texture_contrast"] == 0.5 and "event_shot_noise_hz" not in saved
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
    pts = rng.uniform(-50, 50, (200, 3))
    colour = np.array([0.6, 0.5, 0.4])
    for mat in range(R.M_FLAT + 1):
        for normal in ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0)):
            flat = {R._albedo(mat, colour, 99, *p, *normal, 0.0, 1.0, 0.0) for p in pts}
            assert len(flat) == 1, (mat, normal)
            textured = {R._albedo(mat, colour, 99, *p, *normal, 0.0, 1.0, 1.0) for p in pts}
            assert mat in (R.M_FLAT, R.M_LAMP, R.M_TAILLIGHT) or len(textured) > 100, mat
    road = np.array([0.0, 7.0, 3.5, 3.3, 0.15, 5.0])
    for lat in (0.0, 8.0, 20.0):  # road, sidewalk, verge: one colour each
        flat = {R._ground_albedo(s, lat + d, road, 0.0, 0.0) for s in rng.uniform(0, 50, 50) for d in (-0.4, 0.4)}
        assert len(flat) == 1, lat


def test_low_texture_scene_gives_fewer_events_under_the_same_motion():
    counts = [len(SequenceEngine(small(lighting="day", ego_mode="driving", texture_contrast=c), 0, 0, 1).sample(0).events)
              for c in (1.0, 0.0)]
    assert counts[1] < 0.5 * counts[0]
