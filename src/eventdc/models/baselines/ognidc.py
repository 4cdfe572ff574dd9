"""OGNI-DC: Zuo & Deng, "OGNI-DC: Robust Depth Completion with Optimization-Guided Neural Iterations",
ECCV 2024.

The network does not regress depth; a ConvGRU iteratively refines a field of depth *gradients*
``G = (g_x, g_y)``, and a differentiable Depth Integration Layer (DIL) turns it into depth by solving

    min_D  Σ (∂_x D − g_x)² + (∂_y D − g_y)²  +  λ Σ_{LiDAR} (D − S)²

(forward differences; the normal equations ``(∇ᵀ∇ + λM) D = ∇ᵀG + λMS`` are solved by conjugate
gradients, warm-started from the previous depth and unrolled so that autograd differentiates it).
The GRU runs at 1/``gru_stride`` resolution (RAFT-style, as OGNI-DC); gradients are upsampled
bilinearly and integrated at full resolution. ``iteration_preds`` holds the depth after each GRU step
(for OGNI-DC's sequence loss).
"""

from __future__ import annotations

from typing import Sequence

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from eventdc.errors import EventDCError
from eventdc.models.baselines.common import RGBDUNet, check_rgbd, register_sizes, scaled, sparse_mask
from eventdc.models.encoders import conv_norm_act, make_norm
from eventdc.models.propagation import image_gradient, integrate_gradients


def integrate_depth(gx: Tensor, gy: Tensor, sparse: Tensor, initial: Tensor, steps: int,
                    sparse_weight: float = 1.0) -> Tensor:
    """The DIL: ``steps`` conjugate-gradient steps on the least-squares problem above, from ``initial``.

    ``sparse`` (B×1×H×W, 0 = no point) anchors the solution; without any point only the gradient term
    is fitted (the constant offset then stays that of ``initial``).
    """
    return integrate_gradients(gx, gy, sparse, sparse_weight * sparse_mask(sparse), initial, steps)


class ConvGRU(nn.Module):
    def __init__(self, hidden: int, inputs: int):
        super().__init__()
        self.zr = nn.Conv2d(hidden + inputs, 2 * hidden, 3, padding=1)
        self.q = nn.Conv2d(hidden + inputs, hidden, 3, padding=1)

    def forward(self, h: Tensor, x: Tensor) -> Tensor:
        z, r = torch.sigmoid(self.zr(torch.cat((h, x), 1))).chunk(2, 1)
        q = torch.tanh(self.q(torch.cat((r * h, x), 1)))
        return (1 - z) * h + z * q


class OGNIDC(nn.Module):
    """Output: ``pred`` (m), ``init`` (m), ``gradients`` (B×2×H×W, m per pixel), ``iteration_preds``."""

    size_multiple = RGBDUNet.size_multiple

    def __init__(self, width: float = 1.0, blocks: Sequence[int] = (3, 4, 6, 3), norm: str = "batch",
                 hidden: int = 64, iterations: int = 5, cg_steps: int = 5, gru_stride: int = 4,
                 sparse_weight: float = 1.0, depth_scale: float = 10.0):
        super().__init__()
        if gru_stride not in (1, 2, 4, 8, 16):
            raise EventDCError(f"gru_stride must be a power of two up to 16, got {gru_stride}")
        nf = make_norm(norm)
        self.depth_scale, self.iterations, self.cg_steps = float(depth_scale), int(iterations), int(cg_steps)
        self.gru_stride, self.sparse_weight = int(gru_stride), float(sparse_weight)
        self.backbone = RGBDUNet(scaled((64, 64, 128, 256, 512), width), tuple(blocks), norm)
        c = self.backbone.out_channels
        hid = scaled((hidden,), width)[0]
        self.depth_head = nn.Conv2d(c, 1, 3, padding=1)
        self.context = nn.Sequential(nn.AvgPool2d(gru_stride) if gru_stride > 1 else nn.Identity(),
                                     conv_norm_act(c, 2 * hid, nf))
        # Motion-encoder analogue: current gradients and the gradients of the current depth.
        self.state_encoder = nn.Sequential(nn.Conv2d(4, hid, 3, padding=1), nn.ReLU(inplace=True))
        self.gru = ConvGRU(hid, 2 * hid)
        self.gradient_head = nn.Sequential(nn.Conv2d(hid, hid, 3, padding=1), nn.ReLU(inplace=True),
                                           nn.Conv2d(hid, 2, 3, padding=1))

    def _down(self, x: Tensor) -> Tensor:
        # Gradients are in full-resolution pixel units at every scale: average, don't rescale.
        return F.avg_pool2d(x, self.gru_stride) if self.gru_stride > 1 else x

    def _up(self, x: Tensor, size) -> Tensor:
        return F.interpolate(x, size=size, mode="bilinear", align_corners=False) if self.gru_stride > 1 else x

    def forward(self, sample: dict) -> dict:
        rgb, sparse = check_rgbd(sample, "OGNI-DC", self.size_multiple)
        s = sparse / self.depth_scale
        feats = self.backbone(rgb, s)[-1]
        init = self.depth_head(feats)
        h, ctx = self.context(feats).chunk(2, 1)
        h, ctx = torch.tanh(h), torch.relu(ctx)
        depth = init
        grads = torch.cat(image_gradient(init), 1)
        grads_low = self._down(grads)
        preds = []
        for _ in range(self.iterations):
            current = self._down(torch.cat(image_gradient(depth), 1))
            h = self.gru(h, torch.cat((ctx, self.state_encoder(torch.cat((grads_low, current), 1))), 1))
            grads_low = grads_low + self.gradient_head(h)
            grads = self._up(grads_low, rgb.shape[-2:])
            depth = integrate_depth(grads[:, :1], grads[:, 1:], s, depth, self.cg_steps, self.sparse_weight)
            preds.append(depth * self.depth_scale)
        pred = preds[-1] if self.training else preds[-1].clamp_min(0.0)
        return {"pred": pred, "init": init * self.depth_scale, "gradients": grads * self.depth_scale,
                "iteration_preds": preds}


register_sizes("ognidc", OGNIDC, {}, {"width": 0.25, "blocks": (2, 2, 2, 2)},
               "OGNI-DC (Zuo & Deng): ConvGRU on depth gradients + differentiable depth integration")
