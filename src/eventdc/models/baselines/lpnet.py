"""LP-Net: "Learning Inverse Laplacian Pyramid for Progressive Depth Completion" (2025).

The depth is predicted coarse to fine as an inverse Laplacian pyramid:
- a global depth at 1/16 resolution from a multi-path feature pyramid (MFP): the encoder features
  of every scale, pooled to 1/16 and fused, so the coarse estimate sees the whole scene;
- at each finer scale (1/8 .. 1) the previous depth is upsampled ×2 (bilinear) and a high-frequency
  residual predicted from the decoder features of that scale is added (one Laplacian level);
- then the selective depth filter (SDF) of that scale: a smoothing filter (a per-pixel 3×3 kernel
  with softmax weights) and a sharpening filter (unsharp masking with its own per-pixel kernel), mixed
  per pixel by a learned selection map. Both filters leave a constant depth unchanged.
The pyramid (coarse to fine, m) is returned as ``pyramid``.
"""

from __future__ import annotations

from typing import Sequence

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from eventdc.models.baselines.common import RGBDUNet, check_rgbd, register_sizes, scaled
from eventdc.models.encoders import conv_norm_act, make_norm


def local_filter(d: Tensor, logits: Tensor) -> Tensor:
    """``d`` (B×1×H×W) filtered with per-pixel 3×3 softmax(``logits``) weights; edges replicated."""
    b, _, h, w = d.shape
    patches = F.unfold(F.pad(d, (1, 1, 1, 1), mode="replicate"), 3).view(b, 9, h, w)
    return (patches * torch.softmax(logits, 1)).sum(1, keepdim=True)


class SelectiveDepthFilter(nn.Module):
    """SDF: s·smooth(d) + (1 − s)·sharpen(d), kernels and selection s predicted from features and d."""

    def __init__(self, c: int):
        super().__init__()
        self.predict = nn.Conv2d(c + 1, 9 + 9 + 1 + 1, 3, padding=1)

    def forward(self, d: Tensor, feats: Tensor) -> Tensor:
        p = self.predict(torch.cat((feats, d), 1))
        smooth = local_filter(d, p[:, :9])
        amount = F.softplus(p[:, 19:20])
        sharp = d + amount * (d - local_filter(d, p[:, 9:18]))
        select = torch.sigmoid(p[:, 18:19])
        return select * smooth + (1 - select) * sharp


class LPNet(nn.Module):
    """Output: ``pred`` (m) and ``pyramid`` (depth per scale, coarse to fine, m)."""

    size_multiple = RGBDUNet.size_multiple

    def __init__(self, width: float = 1.0, blocks: Sequence[int] = (3, 4, 6, 3), norm: str = "batch",
                 depth_scale: float = 10.0):
        super().__init__()
        nf = make_norm(norm)
        self.depth_scale = float(depth_scale)
        chans = scaled((64, 64, 128, 256, 512), width)
        self.backbone = RGBDUNet(chans, tuple(blocks), norm)
        enc = self.backbone.encoder_channels
        c_mfp = enc[-1]
        self.mfp_paths = nn.ModuleList(nn.Conv2d(c, c_mfp, 1, bias=False) for c in enc)
        self.global_head = nn.Sequential(conv_norm_act(c_mfp, c_mfp, nf), nn.Conv2d(c_mfp, 1, 3, padding=1))
        # Decoder features (strides 8, 4, 2, 1) have these channels, per RGBDUNet's decoder.
        dec = [chans[3] + chans[4], chans[2] + chans[3], chans[1] + chans[2], chans[1] + enc[0]]
        self.residual_heads = nn.ModuleList(nn.Conv2d(c, 1, 3, padding=1) for c in dec)
        self.filters = nn.ModuleList(SelectiveDepthFilter(c) for c in dec)

    def forward(self, sample: dict) -> dict:
        rgb, sparse = check_rgbd(sample, "LPNet", self.size_multiple)
        coarse, decoder = self.backbone.encode_decode(rgb, sparse / self.depth_scale)
        size = coarse[-1].shape[-2:]
        mfp = sum(path(F.adaptive_avg_pool2d(f, size)) for path, f in zip(self.mfp_paths, coarse))
        d = self.global_head(torch.relu(mfp))
        pyramid = [d]
        for feats, residual, sdf in zip(decoder, self.residual_heads, self.filters):
            d = F.interpolate(d, scale_factor=2, mode="bilinear", align_corners=False) + residual(feats)
            d = sdf(d, feats)
            pyramid.append(d)
        pyramid = [p * self.depth_scale for p in pyramid]
        pred = pyramid[-1] if self.training else pyramid[-1].clamp_min(0.0)
        return {"pred": pred, "pyramid": pyramid}


register_sizes("lpnet", LPNet, {}, {"width": 0.22, "blocks": (2, 2, 2, 2)},
               "LP-Net: inverse Laplacian pyramid with multi-path global depth and selective depth filters")
