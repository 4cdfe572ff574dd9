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


class PerImageFill(nn.Module):
    """A non-learned method as a model (no parameters): ``fill`` (H×W float32 m -> H×W) per image of
    ``batch["sparse"]``, on the CPU in numpy; ``pred`` comes back on the input's device and dtype.
    An image without any LiDAR point gets 0 (no depth) everywhere, so one empty sweep does not abort
    an evaluation; it then scores as missing depth."""

    size_multiple = 1

    def fill(self, sparse_m: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def forward(self, batch: dict) -> dict:
        if "sparse" not in batch:
            raise EventDCError(f"{type(self).__name__} input has no 'sparse' (got keys: {', '.join(sorted(batch))})")
        sparse = batch["sparse"]
        if sparse.dim() != 4 or sparse.shape[1] != 1:
            raise EventDCError(f"{type(self).__name__} input 'sparse' has shape {tuple(sparse.shape)}, "
                               f"expected B×1×H×W")
        filled = []
        for image in sparse:
            s = image[0].detach().cpu().float().numpy()
            out = self.fill(s) if (s > 0).any() else np.zeros_like(s)
            filled.append(torch.from_numpy(np.ascontiguousarray(out, dtype=np.float32)))
        return {"pred": torch.stack(filled)[:, None].to(device=sparse.device, dtype=sparse.dtype)}


class NearestFill(PerImageFill):
    """The nearest-LiDAR-point fill as a model (no parameters): ``pred`` from ``batch["sparse"]``."""

    def fill(self, sparse_m: np.ndarray) -> np.ndarray:
        return nearest_fill(sparse_m)


@register_model("nearest", "nearest-LiDAR-point fill (non-learned floor)")
def _nearest() -> NearestFill:
    return NearestFill()
