import numpy as np
import pytest

from eventdc.errors import EventDCError
from eventdc.geometry import (invert_pose, make_pose, project_points, project_to_pixels, rotation_xyz,
                              transform_points)

K = np.array([[100.0, 0, 15.5], [0, 100.0, 7.5], [0, 0, 1]])


def test_transform_points_matches_homogeneous_product(rng):
    T = make_pose(rotation_xyz(0.1, -0.2, 0.7), [1.0, -2.0, 3.0])
    pts = rng.normal(size=(20, 3))
    ref = (T @ np.c_[pts, np.ones(20)].T).T[:, :3]
    np.testing.assert_allclose(transform_points(pts, T), ref, atol=1e-12)
    np.testing.assert_allclose(transform_points(transform_points(pts, T), invert_pose(T)), pts, atol=1e-12)


def test_project_points_lands_on_rounded_pixel_with_depth():
    # x/z*fx + cx = 0.5/5*100 + 15.5 = 25.5 -> pixel 26 (round half up); y -> 7.5 + 10 = 17.5 out of 16 rows
    pts = np.array([[0.5, 0.0, 5.0], [0.0, 0.1, 2.0], [0.0, 0.0, -1.0], [10.0, 0.0, 1.0]])
    depth = project_points(pts, K, 16, 32)
    assert depth[8, 26] == pytest.approx(5.0)  # v = 7.5 -> 8
    assert depth[int(np.floor(7.5 + 5 + 0.5)), 16] == pytest.approx(2.0)
    assert np.count_nonzero(depth) == 2  # z <= 0 and out-of-image points dropped


def test_project_points_nearest_wins_and_values():
    pts = np.array([[0.0, 0.0, 10.0], [0.0, 0.0, 4.0], [0.0, 0.0, 7.0]])
    depth = project_points(pts, K, 16, 32)
    assert depth[8, 16] == pytest.approx(4.0)
    beams = project_points(pts, K, 16, 32, values=np.array([3, 9, 5]))
    assert beams[8, 16] == 9
    with pytest.raises(EventDCError, match="values"):
        project_points(pts, K, 16, 32, values=np.ones(2))


def test_occlusion_window_removes_background_behind_near_point():
    # A far point one pixel away from a near one: kept without the window, removed with it.
    near = [0.0, 0.0, 2.0]
    far = [1.0 / 100.0 * 20.0, 0.0, 20.0]  # one pixel to the right at 20 m
    isolated_far = [0.2 * 20.0 / 100.0 * 40, 0.0, 20.0]
    pts = np.array([near, far, isolated_far])
    plain = project_points(pts, K, 16, 32)
    assert np.count_nonzero(plain) == 3
    filtered = project_points(pts, K, 16, 32, occlusion_window=3)
    assert filtered[8, 16] == pytest.approx(2.0)
    assert filtered[8, 17] == 0
    assert np.count_nonzero(filtered) == 2


def test_project_to_pixels_inverse_of_backprojection(rng):
    u = rng.uniform(0, 31, 50)
    v = rng.uniform(0, 15, 50)
    z = rng.uniform(1, 50, 50)
    pts = np.c_[(u - K[0, 2]) / K[0, 0] * z, (v - K[1, 2]) / K[1, 1] * z, z]
    uu, vv, zz = project_to_pixels(pts, K)
    np.testing.assert_allclose(np.c_[uu, vv, zz], np.c_[u, v, z], atol=1e-9)


def test_bad_shapes_are_refused():
    with pytest.raises(EventDCError, match=r"\(N, 3\)"):
        transform_points(np.zeros((3, 2)), np.eye(4))
    with pytest.raises(EventDCError, match="4x4"):
        transform_points(np.zeros((3, 3)), np.eye(3))
    with pytest.raises(EventDCError, match="3x3"):
        project_points(np.zeros((3, 3)), np.eye(4), 4, 4)
