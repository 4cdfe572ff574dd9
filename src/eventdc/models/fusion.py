"""EventDC's two fusion blocks (docs/model.md, "The method"): EMA in the encoder, LDF in the decoder."""

from __future__ import annotations

from typing import Callable

import torch
from torch import Tensor, nn

from eventdc.models.encoders import conv_norm_act
from eventdc.ops import DeformConv2d


class _Aligner(nn.Module):
    """A DCN whose offsets come from a guide feature, or a plain 3x3 conv (``deformable=False``)."""

    def __init__(self, channels: int, guide_channels: int, deformable: bool, learn_mask: bool,
                 backend: str | None):
        super().__init__()
        self.deformable = deformable
        if deformable:
            self.conv = DeformConv2d(channels, channels, 3, guide_channels=guide_channels,
                                     learn_mask=learn_mask, backend=backend)
        else:
            self.conv = nn.Conv2d(channels, channels, 3, padding=1)

    def forward(self, x: Tensor, guide: Tensor) -> Tensor:
        return self.conv(x, guide) if self.deformable else self.conv(x)


class EMA(nn.Module):
    """Event-Modulated Alignment at one encoder stage.

    ``[E^I, E^S] = split(conv(E))``; ``Q̄ = I + α·E^I``, ``Q̃ = S + β·E^S``; offsets (and Δm when
    ``learn_mask``) predicted from Q̄ / Q̃ drive DCNs on the *original* I and S;
    ``F = conv(Î + Ŝ)``. Without events (``use_events=False``) the offsets come from I and S alone.
    ``align_rgb=False`` (ours; design round 20, for the latency) aligns the depth only: ``Î = I``, and the split
    gives ``E^S`` alone. The LiDAR is what is misaligned on moving objects; the image is at the frame time.
    """

    def __init__(self, channels: int, norm: Callable, use_events: bool = True, deformable: bool = True,
                 learn_mask: bool = False, scale_init: float = 1.0, backend: str | None = None,
                 align_rgb: bool = True):
        super().__init__()
        self.use_events = use_events
        self.aligns_rgb = bool(align_rgb)
        if use_events:
            self.event_split = nn.Conv2d(channels, (2 if align_rgb else 1) * channels, 3, padding=1)
            if align_rgb:
                self.alpha = nn.Parameter(torch.tensor(float(scale_init)))
            self.beta = nn.Parameter(torch.tensor(float(scale_init)))
        if align_rgb:
            self.align_rgb = _Aligner(channels, channels, deformable, learn_mask, backend)
        self.align_depth = _Aligner(channels, channels, deformable, learn_mask, backend)
        self.fuse = conv_norm_act(channels, channels, norm)

    def forward(self, rgb: Tensor, depth: Tensor, events: Tensor | None) -> tuple[Tensor, Tensor, Tensor]:
        """(B,C,h,w) ×3 -> fused F, aligned Î, aligned Ŝ (all B×C×h×w)."""
        guide_rgb, guide_depth = rgb, depth
        if self.use_events:
            split = self.event_split(events)
            if self.aligns_rgb:
                e_rgb, e_depth = split.chunk(2, dim=1)
                guide_rgb = rgb + self.alpha * e_rgb
            else:
                e_depth = split
            guide_depth = depth + self.beta * e_depth
        aligned_rgb = self.align_rgb(rgb, guide_rgb) if self.aligns_rgb else rgb
        aligned_depth = self.align_depth(depth, guide_depth)
        return self.fuse(aligned_rgb + aligned_depth), aligned_rgb, aligned_depth


class LDF(nn.Module):
    """Local Depth Filtering at one decoder stage.

    ``D̂ = DCN(D)`` with offsets and a learnable modulation predicted from ``[D, E]``;
    ``m = sigmoid(conv(E))``; output ``m·D̂ + (1 − m)·D``: filtered depth only where events show
    motion. Without events both the offsets and the mask are predicted from D.
    """

    def __init__(self, channels: int, event_channels: int | None, deformable: bool = True,
                 backend: str | None = None):
        super().__init__()
        self.use_events = event_channels is not None
        guide = channels + (event_channels or 0)
        self.filter = _Aligner(channels, guide, deformable, learn_mask=True, backend=backend)
        # An identity kernel: with the zero-initialised offsets and a mask of 1, D̂ = D, so LDF starts as
        # the identity whatever the motion mask (a random kernel changed its input by ~60 %).
        nn.init.dirac_(self.filter.conv.weight)
        nn.init.zeros_(self.filter.conv.bias)
        self.motion = nn.Conv2d(event_channels or channels, 1, 3, padding=1)

    def forward(self, depth: Tensor, events: Tensor | None) -> tuple[Tensor, Tensor]:
        """(B,C,h,w), (B,Ce,h,w) -> filtered depth feature (B,C,h,w), motion mask (B,1,h,w)."""
        guide = torch.cat((depth, events), 1) if self.use_events else depth
        filtered = self.filter(depth, guide)
        mask = torch.sigmoid(self.motion(events if self.use_events else depth))
        return mask * filtered + (1 - mask) * depth, mask
