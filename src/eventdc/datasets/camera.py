"""Camera intrinsics with distortion, and the two maps the builders need from them.

``point_map`` sends every raw pixel of a sensor to its position in a target pinhole view (used to
move events); ``remap_image`` resamples a raw image into that view (used for RGB). Both take an
optional rotation ``R`` (raw camera frame -> target frame) and the target ``P`` (3x3), so one call
undistorts, rotates (e.g. into another camera's frame, at infinite depth) and re-projects.
Distortion models: ``radtan``/``plumb_bob`` (OpenCV k1 k2 p1 p2 [k3]) and ``equidistant``
(Kannala-Brandt fisheye k1..k4, OpenCV's ``cv2.fisheye``; MVSEC's DAVIS cameras use it).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from eventdc.errors import EventDCError

RADTAN = ("radtan", "plumb_bob", "pinhole", "none")
EQUIDISTANT = ("equidistant", "fisheye", "kannala_brandt")


@dataclass
class Camera:
    """Pinhole K (3x3), distortion coefficients, model and image size (width, height)."""

    K: np.ndarray
    width: int
    height: int
    dist: np.ndarray = field(default_factory=lambda: np.zeros(0))
    model: str = "radtan"

    def __post_init__(self) -> None:
        self.K = np.asarray(self.K, dtype=np.float64)
        self.dist = np.asarray(self.dist, dtype=np.float64).ravel()
        self.model = str(self.model).lower()
        if self.K.shape != (3, 3):
            raise EventDCError(f"K must be 3x3, got shape {self.K.shape}")
        if not np.isfinite(self.K).all() or self.K[0, 0] <= 0 or self.K[1, 1] <= 0:
            raise EventDCError(f"K must have positive focal lengths, got fx={self.K[0, 0]}, fy={self.K[1, 1]}")
        if self.width <= 0 or self.height <= 0:
            raise EventDCError(f"image size must be positive, got {self.width}x{self.height}")
        if self.model not in RADTAN + EQUIDISTANT:
            raise EventDCError(f"unknown distortion model {self.model!r} (radtan/plumb_bob or equidistant)")
        if self.model in EQUIDISTANT and self.dist.size != 4:
            raise EventDCError(f"the equidistant model needs 4 coefficients, got {self.dist.size}")
        if self.model in RADTAN and self.dist.size not in (0, 4, 5, 8, 12, 14):
            raise EventDCError(f"radtan needs 4, 5 or 8 coefficients (k1 k2 p1 p2 [k3 ...]), got {self.dist.size}")

    @classmethod
    def from_intrinsics(cls, intrinsics, width: int, height: int, dist=(), model: str = "radtan") -> "Camera":
        """From ``[fx, fy, cx, cy]`` (Kalibr, DSEC) or a 3x3 matrix."""
        arr = np.asarray(intrinsics, dtype=np.float64)
        if arr.shape == (4,):
            fx, fy, cx, cy = arr
            arr = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]])
        return cls(arr, int(width), int(height), np.asarray(dist, dtype=np.float64), model)

    @property
    def fisheye(self) -> bool:
        return self.model in EQUIDISTANT

    def _dist(self) -> np.ndarray:
        return self.dist if self.dist.size else np.zeros(4)

    def point_map(self, R: np.ndarray | None = None, P: np.ndarray | None = None) -> np.ndarray:
        """H x W x 2 float32: where each raw pixel lands in the view (R, P); P defaults to K."""
        P = self.K if P is None else np.asarray(P, dtype=np.float64)[:3, :3]
        R = np.eye(3) if R is None else np.asarray(R, dtype=np.float64)
        xs, ys = np.meshgrid(np.arange(self.width, dtype=np.float64), np.arange(self.height, dtype=np.float64))
        pts = np.stack([xs.ravel(), ys.ravel()], axis=1)[:, None, :]
        if self.fisheye:
            out = cv2.fisheye.undistortPoints(pts, self.K, self._dist(), R=R, P=P)
        else:
            out = cv2.undistortPoints(pts, self.K, self._dist(), R=R, P=P)
        if not self.fisheye:
            # Points behind the rotated view would come back mirrored; the map marks them invalid.
            rays = cv2.undistortPoints(pts, self.K, self._dist()).reshape(-1, 2)
            z = (np.column_stack([rays, np.ones(len(rays))]) @ R.T)[:, 2]
            out = out.reshape(-1, 2)
            out[z <= 0] = np.nan
        return out.reshape(self.height, self.width, 2).astype(np.float32)

    def view_maps(self, width: int, height: int, P: np.ndarray | None = None, R: np.ndarray | None = None,
                  t: np.ndarray | None = None, plane_depth_m: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """For every pixel of a ``width`` x ``height`` pinhole view ``P``, where to sample this camera's
        raw (distorted) image: the ``cv2.remap`` maps.

        ``R``, ``t``: this camera -> the view (``X_view = R @ X_cam + t``). Each view pixel's ray is
        cut with the plane ``Z_view = plane_depth_m``; ``None`` puts the plane at infinity, where
        only ``R`` matters (then this equals ``cv2.initUndistortRectifyMap``). A finite plane
        removes the parallax of the baseline ``t`` for scene points near that depth.
        """
        P = self.K if P is None else np.asarray(P, dtype=np.float64)[:3, :3]
        R = np.eye(3) if R is None else np.asarray(R, dtype=np.float64)
        t = np.zeros(3) if t is None else np.asarray(t, dtype=np.float64).reshape(3)
        xs, ys = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
        rays = np.stack([xs.ravel(), ys.ravel(), np.ones(xs.size)], axis=1) @ np.linalg.inv(P).T
        inv_depth = 0.0 if plane_depth_m is None else 1.0 / float(plane_depth_m)
        # X_cam = R^T (d * ray - t), up to the scale 1/d that projection ignores.
        pts = (rays - inv_depth * t) @ R
        behind = pts[:, 2] <= 1e-9
        pts[behind] = [0.0, 0.0, 1.0]
        if self.fisheye:
            uv = cv2.fisheye.projectPoints(pts[:, None, :], np.zeros(3), np.zeros(3), self.K, self._dist())[0]
        else:
            uv = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), self.K, self._dist())[0]
        uv = uv.reshape(-1, 2)
        uv[behind] = -1.0
        return (uv[:, 0].reshape(height, width).astype(np.float32), uv[:, 1].reshape(height, width).astype(np.float32))

    def remap_image(self, image: np.ndarray, width: int, height: int, R: np.ndarray | None = None,
                    P: np.ndarray | None = None, t: np.ndarray | None = None, plane_depth_m: float | None = None,
                    interpolation: int = cv2.INTER_LINEAR) -> np.ndarray:
        """Resample a raw image of this camera into the ``width`` x ``height`` view (see ``view_maps``)."""
        if image.shape[:2] != (self.height, self.width):
            raise EventDCError(f"image is {image.shape[1]}x{image.shape[0]}, the calibration says "
                               f"{self.width}x{self.height}")
        key = (width, height, None if R is None else np.asarray(R, np.float64).tobytes(),
               None if P is None else np.asarray(P, np.float64)[:3, :3].tobytes(),
               None if t is None else np.asarray(t, np.float64).tobytes(), plane_depth_m)
        cache = self.__dict__.setdefault("_map_cache", {})
        if key not in cache:
            cache.clear()  # one view at a time is the common case; do not grow without bound
            cache[key] = self.view_maps(width, height, P, R, t, plane_depth_m)
        mx, my = cache[key]
        return cv2.remap(image, mx, my, interpolation, borderMode=cv2.BORDER_CONSTANT)
