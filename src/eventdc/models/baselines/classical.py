"""Non-learned depth completion."""

from __future__ import annotations

import cv2
import numpy as np

from eventdc.errors import EventDCError


def nearest_fill(sparse_m: np.ndarray) -> np.ndarray:
    """Give every pixel the depth of its nearest LiDAR point (exact Euclidean distance transform)."""
    sparse = np.asarray(sparse_m, dtype=np.float32).squeeze()
    valid = sparse > 0
    if not valid.any():
        raise EventDCError("sparse depth has no valid point to fill from")
    _, labels = cv2.distanceTransformWithLabels((~valid).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE,
                                                labelType=cv2.DIST_LABEL_PIXEL)
    ys, xs = np.nonzero(valid.T.T)
    # Labels number the zero pixels of the input in row-major scan order, starting at 1.
    lut = np.zeros(labels.max() + 1, np.float32)
    lut[1:len(ys) + 1] = sparse[ys, xs]
    return lut[labels]
