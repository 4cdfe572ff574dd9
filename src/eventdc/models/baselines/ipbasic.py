"""IP-Basic: Ku, Harakeh, Waslander, "In Defense of Classical Image Processing: Fast Depth Completion on
the CPU", CRV 2018 — the "fast" pipeline, in OpenCV, with no learning.

Depths are inverted (``max_depth − d``) so that OpenCV's max-filter dilation lets near points win over
far ones, then: 5×5 diamond dilation, 5×5 closing, 7×7 dilation into the remaining holes, optionally
(``extrapolate``) each column's top value extended to the image top and a 31×31 dilation into what is
still empty, a 5×5 median blur, and a 5×5 bilateral (the KITTI default) or Gaussian blur, and the
inversion undone. Pixels still empty at the end stay 0.

``ip_basic_fill_torch`` is the same pipeline in PyTorch (batched, differentiable, traceable to ONNX:
max-pooling, min/max, padding, a fixed separable blur), with the Gaussian blur; SigNet densifies with it.
"""

from __future__ import annotations

import cv2
import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor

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


def _dilate(x: Tensor, size: int | tuple[int, int]) -> Tensor:
    """Grey dilation by a full rectangle (outside the image counts as -inf, as OpenCV's default).

    A rectangle's max filter is separable: a column pass, then a row pass.
    """
    kh, kw = (size, size) if isinstance(size, int) else size
    if kh > 1:
        x = F.max_pool2d(x, (kh, 1), 1, (kh // 2, 0))
    return F.max_pool2d(x, (1, kw), 1, (0, kw // 2)) if kw > 1 else x


def _dilate_diamond_5(x: Tensor) -> Tensor:
    # The 5x5 diamond is the union of a 5x1, a 1x5 and a 3x3 rectangle.
    return torch.maximum(torch.maximum(_dilate(x, (5, 1)), _dilate(x, (1, 5))), _dilate(x, 3))


def _batcher_pairs(n: int) -> list[tuple[int, int]]:
    """Comparators (i, j), i < j, of Batcher's odd-even merge sort of ``n`` wires, in order."""
    pairs, p = [], 1
    while p < n:
        k = p
        while k >= 1:
            for j in range(k % p, n - k, 2 * k):
                for i in range(min(k, n - j - k)):
                    if (i + j) // (2 * p) == (i + j + k) // (2 * p):
                        pairs.append((i + j, i + j + k))
            k //= 2
        p *= 2
    return pairs


def _selection_pairs(n: int, rank: int) -> list[tuple[int, int]]:
    """The comparators of the sorting network that the value ending on wire ``rank`` depends on."""
    needed, kept = {rank}, []
    for i, j in reversed(_batcher_pairs(n)):
        if i in needed or j in needed:
            kept.append((i, j))
            needed |= {i, j}
    return kept[::-1]


_MEDIAN_25 = _selection_pairs(25, 12)  # 113 of the network's 140 comparators


def _median_5(x: Tensor) -> Tensor:
    """5x5 median with replicated borders (OpenCV's ``medianBlur``), by a min/max selection network
    on the 25 shifted images (exact; several times faster than a sort along a new axis)."""
    h, w = x.shape[-2:]
    padded = F.pad(x, (2, 2, 2, 2), mode="replicate")
    wires = [padded[..., i:i + h, j:j + w] for i in range(5) for j in range(5)]
    for i, j in _MEDIAN_25:
        wires[i], wires[j] = torch.minimum(wires[i], wires[j]), torch.maximum(wires[i], wires[j])
    return wires[12]


def _gaussian_5(x: Tensor) -> Tensor:
    """OpenCV's ``GaussianBlur(x, (5, 5), 0)``: the binomial kernel [1 4 6 4 1]/16, reflect-101 borders."""
    k = x.new_tensor([1.0, 4.0, 6.0, 4.0, 1.0]) / 16.0
    x = F.conv2d(F.pad(x, (2, 2, 0, 0), mode="reflect"), k.view(1, 1, 1, 5))
    return F.conv2d(F.pad(x, (0, 0, 2, 2), mode="reflect"), k.view(1, 1, 5, 1))


def ip_basic_fill_torch(sparse: Tensor, max_depth: float = 100.0, extrapolate: bool = True) -> Tensor:
    """:func:`ip_basic_fill` with ``blur="gaussian"`` on a batch (B×1×H×W, m, 0 = empty), in PyTorch.

    Same steps, kernels, thresholds and borders as the OpenCV version (a test checks they agree);
    the inversion depth is chosen per image. Pixels still empty at the end are 0.
    """
    if sparse.dim() != 4 or sparse.shape[1] != 1:
        raise EventDCError(f"IP-Basic needs a B×1×H×W depth batch, got shape {tuple(sparse.shape)}")
    top = (sparse.amax((1, 2, 3), keepdim=True) + 1.0).clamp_min(float(max_depth))
    zero = torch.zeros_like(sparse)
    depth = torch.where(sparse > _VALID, top - sparse, zero)
    depth = _dilate_diamond_5(depth)
    depth = -_dilate(-_dilate(depth, 5), 5)  # closing: dilation, then erosion
    depth = torch.where(depth < _VALID, _dilate(depth, 7), depth)
    if extrapolate:
        measured = depth > _VALID
        # argmax returns the first maximum: the first measured row of each column (0 when none).
        top_rows = measured.to(depth.dtype).argmax(2, keepdim=True)  # B×1×1×W
        top_values = depth.gather(2, top_rows)
        rows = torch.arange(depth.shape[2], device=depth.device).view(1, 1, -1, 1)
        above = (rows < top_rows) & measured.any(2, keepdim=True)
        depth = torch.where(above, top_values.expand_as(depth), depth)
        depth = torch.where(depth < _VALID, _dilate(depth, 31), depth)
    depth = _median_5(depth)
    depth = torch.where(depth > _VALID, _gaussian_5(depth), depth)
    return torch.where(depth > _VALID, top - depth, zero)


class IPBasic(PerImageFill):
    """IP-Basic as a model (no parameters)."""

    def __init__(self, max_depth: float = 100.0, extrapolate: bool = False, blur: str = "bilateral"):
        super().__init__()
        if blur not in BLURS:
            raise EventDCError(f"unknown IP-Basic blur {blur!r} (choose from {', '.join(BLURS)})")
        self.max_depth, self.extrapolate, self.blur = float(max_depth), bool(extrapolate), blur

    def fill(self, sparse_m: np.ndarray) -> np.ndarray:
        return ip_basic_fill(sparse_m, self.max_depth, self.extrapolate, self.blur)


@register_model("ipbasic", "IP-Basic (Ku et al.): classical morphological completion, fast/bilateral (non-learned)",
                options=IPBasic)
def _ipbasic(**overrides) -> IPBasic:
    return IPBasic(**overrides)


@register_model("ipbasic-extrapolate", "IP-Basic with top extrapolation and 31x31 large fill (non-learned)",
                options=IPBasic)
def _ipbasic_extrapolate(**overrides) -> IPBasic:
    return IPBasic(**{"extrapolate": True, **overrides})
