"""IP-Basic: Ku, Harakeh, Waslander, "In Defense of Classical Image Processing: Fast Depth Completion on
the CPU", CRV 2018 — the "fast" pipeline, in OpenCV, with no learning.

Depths are inverted (``max_depth − d``) so that OpenCV's max-filter dilation lets near points win over
far ones, then: 5×5 diamond dilation, 5×5 closing, 7×7 dilation into the remaining holes, optionally
(``extrapolate``) each column's top value extended to the image top and a 31×31 dilation into what is
still empty, a 5×5 median blur, and a 5×5 bilateral (the KITTI default) or Gaussian blur, and the
inversion undone. Pixels still empty at the end stay 0.
"""

from __future__ import annotations

import cv2
import numpy as np

from eventdc.errors import EventDCError
from eventdc.models.baselines.classical import PerImageFill
from eventdc.models.registry import register_model

DIAMOND_KERNEL_5 = np.array([[0, 0, 1, 0, 0],
                             [0, 1, 1, 1, 0],
                             [1, 1, 1, 1, 1],
                             [0, 1, 1, 1, 0],
                             [0, 0, 1, 0, 0]], np.uint8)
BLURS = ("bilateral", "gaussian", "none")
_VALID = 0.1  # metres: the paper's threshold between "empty" and "measured" after inversion


def _full(size: int) -> np.ndarray:
    return np.ones((size, size), np.uint8)


def ip_basic_fill(sparse_m: np.ndarray, max_depth: float = 100.0, extrapolate: bool = False,
                  blur: str = "bilateral") -> np.ndarray:
    """IP-Basic's fast fill of an H×W sparse depth map (m, 0 = empty); returns H×W float32 m.

    ``max_depth`` only sets the inversion; when the data reach beyond it, the data's maximum + 1 m
    is used instead, so no measured point is lost to the inversion.
    """
    if blur not in BLURS:
        raise EventDCError(f"unknown IP-Basic blur {blur!r} (choose from {', '.join(BLURS)})")
    depth = np.array(np.asarray(sparse_m, dtype=np.float32).squeeze(), dtype=np.float32)
    if depth.ndim != 2:
        raise EventDCError(f"IP-Basic needs an H×W depth map, got shape {np.shape(sparse_m)}")
    top = max(float(max_depth), float(depth.max()) + 1.0)
    valid = depth > _VALID
    depth[valid] = top - depth[valid]
    depth[~valid] = 0.0
    depth = cv2.dilate(depth, DIAMOND_KERNEL_5)
    depth = cv2.morphologyEx(depth, cv2.MORPH_CLOSE, _full(5))
    empty = depth < _VALID
    depth[empty] = cv2.dilate(depth, _full(7))[empty]
    if extrapolate:
        measured = depth > _VALID
        top_rows = np.argmax(measured, axis=0)  # first measured row per column (0 when none)
        has_any = measured.any(axis=0)
        top_values = depth[top_rows, np.arange(depth.shape[1])]
        rows = np.arange(depth.shape[0])[:, None]
        above = (rows < top_rows[None, :]) & has_any[None, :]
        depth = np.where(above, top_values[None, :], depth)
        empty = depth < _VALID
        depth[empty] = cv2.dilate(depth, _full(31))[empty]
    depth = cv2.medianBlur(depth, 5)
    if blur == "bilateral":
        depth = cv2.bilateralFilter(depth, 5, 1.5, 2.0)
    elif blur == "gaussian":
        valid = depth > _VALID
        depth[valid] = cv2.GaussianBlur(depth, (5, 5), 0)[valid]
    valid = depth > _VALID
    depth[valid] = top - depth[valid]
    depth[~valid] = 0.0
    return depth


class IPBasic(PerImageFill):
    """IP-Basic as a model (no parameters)."""

    def __init__(self, max_depth: float = 100.0, extrapolate: bool = False, blur: str = "bilateral"):
        super().__init__()
        if blur not in BLURS:
            raise EventDCError(f"unknown IP-Basic blur {blur!r} (choose from {', '.join(BLURS)})")
        self.max_depth, self.extrapolate, self.blur = float(max_depth), bool(extrapolate), blur

    def fill(self, sparse_m: np.ndarray) -> np.ndarray:
        return ip_basic_fill(sparse_m, self.max_depth, self.extrapolate, self.blur)


@register_model("ipbasic", "IP-Basic (Ku et al.): classical morphological completion, fast/bilateral (non-learned)")
def _ipbasic(**overrides) -> IPBasic:
    return IPBasic(**overrides)


@register_model("ipbasic-extrapolate", "IP-Basic with top extrapolation and 31x31 large fill (non-learned)")
def _ipbasic_extrapolate(**overrides) -> IPBasic:
    return IPBasic(**{"extrapolate": True, **overrides})
