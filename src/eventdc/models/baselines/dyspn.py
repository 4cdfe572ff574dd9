"""DySPN: Lin, Cheng, Zhang, Zhou, Ding, "Dynamic Spatial Propagation Network for Depth Completion",
AAAI 2022.

The S2D backbone predicts an initial depth ``h_0``, one affinity per neighbour of a 7×7 window
(48 weights, normalised by their absolute sum as in CSPN) and, for each of the ``iterations`` (6)
steps and each distance ring r = 1, 2, 3 of the window (Chebyshev distance), an attention map
``π_t^r`` in (0, 1). The neighbours of one ring share that attention, so the affinity changes with
the iteration (the "dynamic" part):

    h_{t+1}(x) = (1 − Σ_j π_t^{r(j)} w_j(x)) h_0(x) + Σ_j π_t^{r(j)}(x) w_j(x) h_t(x + j)

The first term is the paper's diffusion suppression: where attention is low the estimate is pulled
back to ``h_0``. Sparse depth is re-injected after every step. Outside the image neighbours are 0.
"""

from __future__ import annotations

from typing import Sequence

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from eventdc.models.baselines.common import RGBDUNet, check_rgbd, register_sizes, scaled, sparse_mask

KERNEL = 7
RINGS = KERNEL // 2


def ring_index() -> Tensor:
    """Ring (1..3) of each of the 48 neighbours of the 7×7 window, row-major without the centre."""
    r = torch.arange(KERNEL) - RINGS
    ring = torch.maximum(r[:, None].abs(), r[None, :].abs()).flatten()
    return torch.cat((ring[:KERNEL * KERNEL // 2], ring[KERNEL * KERNEL // 2 + 1:]))


def window_neighbours(x: Tensor) -> Tensor:
    """The 48 neighbours of every pixel in its 7×7 window (B×48×H×W), zero outside the image."""
    patches = F.unfold(x, KERNEL, padding=RINGS).view(x.shape[0], KERNEL * KERNEL, *x.shape[-2:])
    mid = KERNEL * KERNEL // 2
    return torch.cat((patches[:, :mid], patches[:, mid + 1:]), 1)


def dyspn_propagate(initial: Tensor, affinity: Tensor, attention: Tensor, sparse: Tensor | None = None) -> Tensor:
    """``affinity`` B×48×H×W (normalised), ``attention`` B×T×3×H×W; T steps from ``initial``."""
    ring = ring_index().to(initial.device) - 1
    mask = None if sparse is None else sparse_mask(sparse)
    h = initial
    for t in range(attention.shape[1]):
        w = attention[:, t, ring] * affinity  # B×48×H×W: this step's neighbour weights
        h = (1 - w.sum(1, keepdim=True)) * initial + (w * window_neighbours(h)).sum(1, keepdim=True)
        if mask is not None:
            h = (1 - mask) * h + mask * sparse
    return h


class DySPN(nn.Module):
    """Output: ``pred`` (refined, m), ``init`` (m)."""

    size_multiple = RGBDUNet.size_multiple

    def __init__(self, width: float = 1.0, blocks: Sequence[int] = (3, 4, 6, 3), norm: str = "batch",
                 iterations: int = 6, reinject: bool = True, depth_scale: float = 10.0):
        super().__init__()
        self.depth_scale, self.iterations, self.reinject = float(depth_scale), int(iterations), bool(reinject)
        self.backbone = RGBDUNet(scaled((64, 64, 128, 256, 512), width), tuple(blocks), norm)
        c = self.backbone.out_channels
        self.depth_head = nn.Conv2d(c, 1, 3, padding=1)
        self.affinity_head = nn.Conv2d(c, KERNEL * KERNEL - 1, 3, padding=1)
        self.attention_head = nn.Conv2d(c, self.iterations * RINGS, 3, padding=1)

    def forward(self, sample: dict) -> dict:
        rgb, sparse = check_rgbd(sample, "DySPN", self.size_multiple)
        s = sparse / self.depth_scale
        feats = self.backbone(rgb, s)[-1]
        init = self.depth_head(feats)
        raw = self.affinity_head(feats)
        affinity = raw / (raw.abs().sum(1, keepdim=True) + 1e-8)
        b, _, h, w = raw.shape
        attention = torch.sigmoid(self.attention_head(feats)).view(b, self.iterations, RINGS, h, w)
        out = dyspn_propagate(init, affinity, attention, s if self.reinject else None)
        pred = out * self.depth_scale
        if not self.training:
            pred = pred.clamp_min(0.0)
        return {"pred": pred, "init": init * self.depth_scale}


register_sizes("dyspn", DySPN, {}, {"width": 0.25, "blocks": (2, 2, 2, 2)},
               "DySPN (Lin et al.): dynamic ring-wise attention per propagation step, 7x7, 6 steps")
