"""Rigid transforms and z-buffer projection of 3D points into a pinhole image.

Conventions: camera frames are OpenCV (x right, y down, z forward); poses are 4x4 matrices that
map points from the source frame into the target frame (``p_target = T @ p_source``). Pixel
centres sit at integer coordinates, so a point projects to pixel ``round(fx*x/z + cx)``.
"""

from __future__ import annotations

import cv2
import numpy as np

from eventdc.errors import EventDCError


def _check_points(points: np.ndarray, name: str = "points") -> np.ndarray:
    points = np.asarray(points)
    if points.ndim != 2 or points.shape[1] != 3:
        raise EventDCError(f"{name} must be an (N, 3) array, got shape {points.shape}")
    return points


def transform_points(points: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Apply the 4x4 rigid (or affine) transform ``T`` to ``(N, 3)`` points."""
    points = _check_points(points)
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4):
        raise EventDCError(f"T must be a 4x4 matrix, got shape {T.shape}")
    out = points.astype(np.float64) @ T[:3, :3].T + T[:3, 3]
    return out.astype(np.result_type(points.dtype, np.float32), copy=False)


def project_to_pixels(points_cam: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sub-pixel image coordinates ``(u, v)`` and depth ``z`` of camera-frame points (no culling)."""
    points_cam = _check_points(points_cam, "points_cam").astype(np.float64)
    K = np.asarray(K, dtype=np.float64)
    if K.shape != (3, 3):
        raise EventDCError(f"K must be a 3x3 matrix, got shape {K.shape}")
    z = points_cam[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        x, y = points_cam[:, 0] / z, points_cam[:, 1] / z
    u = K[0, 0] * x + K[0, 1] * y + K[0, 2]
    v = K[1, 1] * y + K[1, 2]
    return u, v, z


def project_points(points_cam: np.ndarray, K: np.ndarray, height: int, width: int, *,
                   values: np.ndarray | None = None, occlusion_window: int = 0,
                   occlusion_margin: float = 0.1) -> np.ndarray:
    """Z-buffer projection: an ``(H, W)`` float32 image holding, per pixel, the depth (or ``values``)
    of the nearest point that lands there; 0 where no point lands.

    Points with ``z <= 0`` or outside the image are dropped. With ``occlusion_window = w > 0`` a
    point is also dropped when a point within the ``w x w`` pixel window around it is nearer by
    more than ``occlusion_margin`` (relative): this removes background points seen through a
    foreground object because the LiDAR sits elsewhere than the camera (parallax).
    """
    if height <= 0 or width <= 0:
        raise EventDCError(f"image size must be positive, got {width}x{height}")
    u, v, z = project_to_pixels(points_cam, K)
    if values is not None:
        values = np.asarray(values)
        if values.shape != (len(z),):
            raise EventDCError(f"values must have shape ({len(z)},), got {values.shape}")
    ui = np.floor(u + 0.5)
    vi = np.floor(v + 0.5)
    keep = (z > 0) & np.isfinite(ui) & np.isfinite(vi) & (ui >= 0) & (ui < width) & (vi >= 0) & (vi < height)
    idx = np.flatnonzero(keep)
    pix = vi[idx].astype(np.int64) * width + ui[idx].astype(np.int64)
    # Nearest point per pixel, ties broken by input order, so the result is fully deterministic.
    order = np.lexsort((idx, z[idx], pix))
    pix_sorted = pix[order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = pix_sorted[1:] != pix_sorted[:-1]
    winner_pix, winner = pix_sorted[first], idx[order[first]]
    depth = np.zeros(height * width, dtype=np.float32)
    depth[winner_pix] = z[winner]
    if occlusion_window > 0:
        near = np.where(depth > 0, depth, np.inf).reshape(height, width)
        kernel = np.ones((int(occlusion_window), int(occlusion_window)), np.uint8)
        local_min = cv2.erode(near, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=np.inf).reshape(-1)
        occluded = depth[winner_pix] > local_min[winner_pix] * (1.0 + occlusion_margin)
        winner_pix, winner = winner_pix[~occluded], winner[~occluded]
        depth[:] = 0
        depth[winner_pix] = z[winner]
    if values is None:
        return depth.reshape(height, width)
    out = np.zeros(height * width, dtype=np.float32)
    out[winner_pix] = values[winner]
    return out.reshape(height, width)


def rotation_z(angle: float) -> np.ndarray:
    """3x3 rotation by ``angle`` radians about the z axis."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_xyz(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """3x3 rotation ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (radians)."""
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    return rotation_z(yaw) @ ry @ rx


def make_pose(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """4x4 transform from a 3x3 rotation and a translation."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.asarray(t, dtype=np.float64).reshape(3)
    return T


def invert_pose(T: np.ndarray) -> np.ndarray:
    """Inverse of a 4x4 rigid transform."""
    T = np.asarray(T, dtype=np.float64)
    R, t = T[:3, :3], T[:3, 3]
    return make_pose(R.T, -R.T @ t)


def sweep_times(sparse: np.ndarray, K: np.ndarray, camera_from_lidar: np.ndarray, rate_hz: float,
                latency_us: float) -> np.ndarray:
    """Capture instant of each sparse-depth point of a rotating LiDAR, in seconds relative to the
    image (negative: before it), as an ``(H, W)`` float32 image; 0 where ``sparse`` has no point.

    The sweep model: the LiDAR turns clockwise seen from above (its azimuth ``atan2(y, x)`` in the
    LiDAR frame decreases, as Velodyne and Ouster units do) at ``rate_hz`` and passes azimuth 0 (its
    x axis) ``latency_us`` before the image. A point's azimuth comes from back-projecting its pixel
    with its depth, so the instant is exact up to the pixel's quantisation.
    """
    sparse = np.asarray(sparse)
    K = np.asarray(K, dtype=np.float64)
    if sparse.ndim != 2:
        raise EventDCError(f"sparse depth must be H x W, got shape {sparse.shape}")
    if K.shape != (3, 3) or np.asarray(camera_from_lidar).shape != (4, 4):
        raise EventDCError("sweep_times needs K (3x3) and camera_from_lidar (4x4)")
    if not rate_hz > 0:
        raise EventDCError(f"the LiDAR rate must be > 0 Hz, got {rate_hz}")
    v, u = np.nonzero(sparse > 0)
    z = sparse[v, u].astype(np.float64)
    rays = np.linalg.solve(K, np.stack([u, v, np.ones_like(u)]).astype(np.float64))  # 3 x N
    points_lidar = transform_points((rays * z).T, invert_pose(camera_from_lidar))
    azimuth = np.arctan2(points_lidar[:, 1], points_lidar[:, 0])
    out = np.zeros(sparse.shape, np.float32)
    out[v, u] = -float(latency_us) * 1e-6 - azimuth / (2 * np.pi * float(rate_hz))
    return out
