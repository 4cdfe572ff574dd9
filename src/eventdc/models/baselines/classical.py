"""Non-learned depth completion."""

from __future__ import annotations

import cv2
import numpy as np
import torch
from torch import nn

from eventdc.errors import EventDCError
from eventdc.models.registry import register_model


def nearest_fill(sparse_m: np.ndarray) -> np.ndarray:
    """Give every pixel the depth of its nearest LiDAR point.

    "Nearest" is OpenCV's 5x5 chamfer distance, within a few percent of Euclidean (OpenCV computes
    labels only for the chamfer masks).
    """
    sparse = np.asarray(sparse_m, dtype=np.float32).squeeze()
    valid = sparse > 0
    if not valid.any():
        raise EventDCError("sparse depth has no valid point to fill from")
    _, labels = cv2.distanceTransformWithLabels((~valid).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_5,
                                                labelType=cv2.DIST_LABEL_PIXEL)
    # Each LiDAR pixel carries its own label; every other pixel gets the label of its nearest one.
    lut = np.zeros(int(labels.max()) + 1, np.float32)
    lut[labels[valid]] = sparse[valid]
    return lut[labels]


class NearestFill(nn.Module):
    """The nearest-LiDAR-point fill as a model (no parameters): ``pred`` from ``batch["sparse"]``."""

    size_multiple = 1

    def forward(self, batch: dict) -> dict:
        sparse = batch["sparse"]
        filled = [torch.from_numpy(nearest_fill(s.detach().cpu().numpy())) for s in sparse]
        return {"pred": torch.stack(filled)[:, None].to(device=sparse.device, dtype=sparse.dtype)}


@register_model("nearest", "nearest-LiDAR-point fill (non-learned floor)")
def _nearest(**overrides) -> NearestFill:
    if overrides:
        raise TypeError(f"takes no options, got {sorted(overrides)}")
    return NearestFill()
