"""Linear interpolation of the sparse points: the Delaunay triangulation of the LiDAR pixels
(``cv2.Subdiv2D``), each triangle filled with the plane through its three depths (barycentric
weights). Outside the points' convex hull there is no triangle; those pixels take the nearest point's
depth (``nearest_fill``), so the output is dense.
"""

from __future__ import annotations

import cv2
import numpy as np
from numba import njit

from eventdc.errors import EventDCError
from eventdc.models.baselines.classical import PerImageFill, nearest_fill
from eventdc.models.registry import register_model


def delaunay_triangles(points_xy: np.ndarray, width: int, height: int) -> np.ndarray:
    """Triangles (T×3 indices into ``points_xy``) of the Delaunay triangulation of integer pixels."""
    subdiv = cv2.Subdiv2D((0, 0, width, height))
    subdiv.insert([(float(x), float(y)) for x, y in points_xy])
    tris = subdiv.getTriangleList().reshape(-1, 3, 2)
    # Triangles touching Subdiv2D's virtual outer vertices lie partly outside the image: drop them.
    inside = ((tris >= 0) & (tris[..., 0:1] < width) & (tris[..., 1:2] < height)).all(axis=(1, 2))
    tris = np.rint(tris[inside]).astype(np.int64)
    lookup = np.full((height, width), -1, np.int64)
    lookup[points_xy[:, 1], points_xy[:, 0]] = np.arange(len(points_xy))
    idx = lookup[tris[..., 1], tris[..., 0]]
    return idx[(idx >= 0).all(axis=1)]


@njit(cache=True)
def _rasterise(xs, ys, zs, triangles, out, filled):
    h, w = out.shape
    for t in range(triangles.shape[0]):
        a, b, c = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        x0, y0, x1, y1, x2, y2 = xs[a], ys[a], xs[b], ys[b], xs[c], ys[c]
        det = (y1 - y2) * (x0 - x2) + (x2 - x1) * (y0 - y2)
        if det == 0.0:
            continue
        for y in range(max(0, int(min(y0, y1, y2))), min(h - 1, int(max(y0, y1, y2))) + 1):
            for x in range(max(0, int(min(x0, x1, x2))), min(w - 1, int(max(x0, x1, x2))) + 1):
                l0 = ((y1 - y2) * (x - x2) + (x2 - x1) * (y - y2)) / det
                l1 = ((y2 - y0) * (x - x2) + (x0 - x2) * (y - y2)) / det
                l2 = 1.0 - l0 - l1
                if l0 >= -1e-9 and l1 >= -1e-9 and l2 >= -1e-9:
                    out[y, x] = l0 * zs[a] + l1 * zs[b] + l2 * zs[c]
                    filled[y, x] = True


def linear_fill(sparse_m: np.ndarray) -> np.ndarray:
    """Piecewise-linear interpolation of an H×W sparse depth map (m, 0 = empty); H×W float32 m."""
    sparse = np.asarray(sparse_m, dtype=np.float32).squeeze()
    if sparse.ndim != 2:
        raise EventDCError(f"linear interpolation needs an H×W depth map, got shape {np.shape(sparse_m)}")
    ys, xs = np.nonzero(sparse > 0)
    if len(xs) == 0:
        raise EventDCError("sparse depth has no valid point to interpolate from")
    h, w = sparse.shape
    out = nearest_fill(sparse).astype(np.float64)
    if len(xs) >= 3:
        points = np.stack((xs, ys), 1).astype(np.int64)
        tris = delaunay_triangles(points, w, h)
        filled = np.zeros((h, w), np.bool_)
        _rasterise(xs.astype(np.float64), ys.astype(np.float64), sparse[ys, xs].astype(np.float64), tris,
                   out, filled)
    return out.astype(np.float32)


class LinearFill(PerImageFill):
    """Linear (Delaunay) interpolation as a model (no parameters)."""

    def fill(self, sparse_m: np.ndarray) -> np.ndarray:
        return linear_fill(sparse_m)


@register_model("linear", "linear interpolation over the Delaunay triangulation of the LiDAR points (non-learned)")
def _linear() -> LinearFill:
    return LinearFill()
