"""S2D: Ma, Cavalheiro, Karaman, "Self-supervised Sparse-to-Dense", ICRA 2019 (the supervised network).

A ResNet-34 encoder on RGB-D (separate RGB and depth stems), a transposed-conv decoder with
concatenated skips, and a final 3×3 conv to depth. Trained here with the project's supervised loss
(``eventdc.losses``); the paper's self-supervised photometric branch is not part of this baseline.
"""

from __future__ import annotations

from typing import Sequence

from torch import nn

from eventdc.models.baselines.common import RGBDUNet, check_rgbd, register_sizes, scaled


class S2D(nn.Module):
    """RGB-D ResNet U-Net regressing depth directly. Output: ``pred`` (B×1×H×W, m)."""

    size_multiple = RGBDUNet.size_multiple

    def __init__(self, width: float = 1.0, blocks: Sequence[int] = (3, 4, 6, 3), norm: str = "batch",
                 depth_scale: float = 10.0):
        super().__init__()
        self.depth_scale = float(depth_scale)
        self.backbone = RGBDUNet(scaled((64, 64, 128, 256, 512), width), tuple(blocks), norm)
        self.head = nn.Conv2d(self.backbone.out_channels, 1, 3, padding=1)

    def forward(self, sample: dict) -> dict:
        rgb, sparse = check_rgbd(sample, "S2D", self.size_multiple)
        feats = self.backbone(rgb, sparse / self.depth_scale)
        pred = self.head(feats[-1]) * self.depth_scale
        return {"pred": pred if self.training else pred.clamp_min(0.0)}


register_sizes("s2d", S2D, {}, {"width": 0.25, "blocks": (2, 2, 2, 2)},
               "S2D (Ma & Karaman): ResNet-34 RGB-D encoder-decoder")
