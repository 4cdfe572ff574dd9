"""NLSPN: Park, Joo, Hu, Liu, Kweon, "Non-Local Spatial Propagation Network for Depth Completion",
ECCV 2020.

The S2D-style ResNet-34 U-Net predicts an initial depth, a confidence map and, per pixel, 8 non-local
neighbours (learned offsets around the 3×3 grid) with their affinities. Affinities are normalised as
published ("TGASS"): ``tanh(a) / γ`` with a learned γ (init 8), multiplied by the confidence sampled at
each neighbour, then divided by ``max(Σ|a|, 1)``; the centre weight is ``1 − Σ a``. Each of the
``iterations`` (18) propagation steps is one deformable conv (``eventdc.ops.deform_conv2d``) with
all-one weights, the offsets, and the affinities as modulation. With ``preserve_input`` the sparse
depth replaces the estimate at LiDAR points after every step, so those points are kept exactly.
"""

from __future__ import annotations

from typing import Sequence

import torch
from torch import Tensor, nn

from eventdc.models.baselines.common import RGBDUNet, check_rgbd, register_sizes, scaled, sparse_mask
from eventdc.ops import deform_conv2d

NEIGHBOURS = 8
_CENTRE = NEIGHBOURS // 2  # tap index of the centre in the 3×3 grid (row-major, 0..8)


def centre_offsets(neighbour_offsets: Tensor) -> Tensor:
    """B×16×H×W neighbour offsets -> B×18×H×W offsets of the 3×3 taps, the centre's fixed at 0."""
    b, _, h, w = neighbour_offsets.shape
    zeros = neighbour_offsets.new_zeros(b, 2, h, w)
    return torch.cat((neighbour_offsets[:, :2 * _CENTRE], zeros, neighbour_offsets[:, 2 * _CENTRE:]), 1)


def centre_weights(affinity: Tensor) -> Tensor:
    """B×8×H×W neighbour affinities -> B×9×H×W tap weights, the centre's 1 − Σ affinity."""
    centre = 1.0 - affinity.sum(1, keepdim=True)
    return torch.cat((affinity[:, :_CENTRE], centre, affinity[:, _CENTRE:]), 1)


def sample_at(x: Tensor, offsets: Tensor, backend: str | None = None) -> Tensor:
    """``x`` (B×1×H×W) bilinearly sampled at the 9 deformed taps of every pixel: B×9×H×W."""
    taps = torch.eye(9, dtype=x.dtype, device=x.device).view(9, 1, 3, 3)
    return deform_conv2d(x, offsets, taps, padding=1, backend=backend)


def normalise_affinity(raw: Tensor, gamma: Tensor, neighbour_confidence: Tensor | None) -> Tensor:
    """TGASS: tanh(raw)/γ, times the neighbours' confidence, scaled so that Σ|a| ≤ 1 per pixel."""
    aff = torch.tanh(raw) / (gamma + 1e-8)
    if neighbour_confidence is not None:
        aff = aff * neighbour_confidence
    return aff / aff.abs().sum(1, keepdim=True).clamp_min(1.0)


def nlspn_propagate(initial: Tensor, offsets: Tensor, weights: Tensor, iterations: int,
                    sparse: Tensor | None = None, backend: str | None = None) -> Tensor:
    """``iterations`` steps of h ← Σ_k w_k h(p + p_k + Δp_k); ``sparse`` re-injected after each step."""
    ones = initial.new_ones(1, 1, 3, 3)
    mask = None if sparse is None else sparse_mask(sparse)
    h = initial
    for _ in range(iterations):
        h = deform_conv2d(h, offsets, ones, padding=1, mask=weights, backend=backend)
        if mask is not None:
            h = (1 - mask) * h + mask * sparse
    return h


class NLSPN(nn.Module):
    """Output: ``pred`` (refined, m), ``init`` (m), ``confidence`` (B×1×H×W in [0, 1])."""

    size_multiple = RGBDUNet.size_multiple

    def __init__(self, width: float = 1.0, blocks: Sequence[int] = (3, 4, 6, 3), norm: str = "batch",
                 iterations: int = 18, preserve_input: bool = True, use_confidence: bool = True,
                 depth_scale: float = 10.0, dcn_backend: str | None = None):
        super().__init__()
        self.depth_scale, self.iterations = float(depth_scale), int(iterations)
        self.preserve_input, self.use_confidence = bool(preserve_input), bool(use_confidence)
        self.dcn_backend = dcn_backend  # None: eventdc.ops' default kernel; or "numba" / "torch" / "torchvision"
        self.backbone = RGBDUNet(scaled((64, 64, 128, 256, 512), width), tuple(blocks), norm)
        c = self.backbone.out_channels
        self.depth_head = nn.Conv2d(c, 1, 3, padding=1)
        self.guide_head = nn.Conv2d(c, 3 * NEIGHBOURS, 3, padding=1)  # 16 offsets + 8 affinities
        self.confidence_head = nn.Sequential(nn.Conv2d(c, 1, 3, padding=1), nn.Sigmoid())
        self.gamma = nn.Parameter(torch.full((1,), float(NEIGHBOURS)))
        # Start at the regular 3×3 grid: learned offsets grow from zero.
        with torch.no_grad():
            self.guide_head.weight[:2 * NEIGHBOURS].zero_()
            self.guide_head.bias[:2 * NEIGHBOURS].zero_()

    def forward(self, sample: dict) -> dict:
        rgb, sparse = check_rgbd(sample, "NLSPN", self.size_multiple)
        s = sparse / self.depth_scale
        feats = self.backbone(rgb, s)[-1]
        init = self.depth_head(feats)
        guide = self.guide_head(feats)
        neighbour_offsets, raw_aff = guide[:, :2 * NEIGHBOURS], guide[:, 2 * NEIGHBOURS:]
        confidence = self.confidence_head(feats)
        offsets = centre_offsets(neighbour_offsets)
        neighbour_conf = None
        if self.use_confidence:
            sampled = sample_at(confidence, offsets, self.dcn_backend)
            neighbour_conf = torch.cat((sampled[:, :_CENTRE], sampled[:, _CENTRE + 1:]), 1)
        aff = normalise_affinity(raw_aff, self.gamma, neighbour_conf)
        h = nlspn_propagate(init, offsets, centre_weights(aff), self.iterations, s if self.preserve_input else None,
                            self.dcn_backend)
        pred = h * self.depth_scale
        if not self.training:
            pred = pred.clamp_min(0.0)
        return {"pred": pred, "init": init * self.depth_scale, "confidence": confidence}


register_sizes("nlspn", NLSPN, {}, {"width": 0.25, "blocks": (2, 2, 2, 2)},
               "NLSPN (Park et al.): non-local spatial propagation, learned offsets, 18 steps")
