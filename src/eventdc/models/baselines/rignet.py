"""RigNet: Yan, Wang, Li, Li, Li, Yang, "RigNet: Repetitive Image Guided Network for Depth
Completion", ECCV 2022.

Two branches, as published:
- Image branch, the repetitive hourglass network (RHN): a stem and ``hourglasses`` small hourglass
  units in series; each unit adds its predecessor's features at every scale, so the image features
  are refined repeatedly. The last unit's multi-scale features guide the depth branch.
- Depth branch: a ResNet encoder on the sparse depth whose every stage ends in a repetitive guidance
  module (RG): ``repeats`` applications of the efficient guided convolution (EG), each taking the image
  features of that scale, and an adaptive fusion (a per-pixel softmax over the repeats' outputs).
  EG factorises the image-dependent kernel into a spatially variant 3×3 kernel per pixel, shared by
  all channels (spatial part), and a channel attention from the pooled image features followed by a
  1×1 conv (cross-channel part), which is what makes it cheaper than GuideNet's full kernels.
A transposed-conv decoder with additive skips predicts the depth.
"""

from __future__ import annotations

from typing import Callable, Sequence

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from eventdc.models.baselines.common import check_rgbd, register_sizes, resnet_stage, scaled, up_conv
from eventdc.models.encoders import conv_norm_act, make_norm


def spatially_variant_conv(x: Tensor, kernels: Tensor) -> Tensor:
    """``x`` B×C×H×W filtered with a per-pixel 3×3 kernel ``kernels`` (B×9×H×W) shared by all channels."""
    b, c, h, w = x.shape
    patches = F.unfold(x, 3, padding=1).view(b, c, 9, h, w)
    return (patches * kernels[:, None]).sum(2)


class EfficientGuidance(nn.Module):
    """EG: spatial kernels and channel attention from the image feature ``g`` applied to ``x``."""

    def __init__(self, c: int, c_guide: int, norm: Callable):
        super().__init__()
        self.kernel = nn.Conv2d(c_guide, 9, 3, padding=1)
        self.channel = nn.Sequential(nn.AdaptiveAvgPool2d(1), nn.Conv2d(c_guide, c, 1), nn.Sigmoid())
        self.mix = nn.Sequential(nn.Conv2d(c, c, 1, bias=False), norm(c), nn.ReLU(inplace=True))

    def forward(self, x: Tensor, g: Tensor) -> Tensor:
        return self.mix(spatially_variant_conv(x, self.kernel(g)) * self.channel(g))


class RepetitiveGuidance(nn.Module):
    """RG: x_{r+1} = x_r + EG_r(x_r, g), then a per-pixel softmax-weighted sum of x_1 .. x_R."""

    def __init__(self, c: int, c_guide: int, repeats: int, norm: Callable):
        super().__init__()
        self.steps = nn.ModuleList(EfficientGuidance(c, c_guide, norm) for _ in range(repeats))
        self.fusion_weights = nn.Conv2d(c * repeats, repeats, 3, padding=1)

    def forward(self, x: Tensor, g: Tensor) -> Tensor:
        outs = []
        for step in self.steps:
            x = x + step(x, g)
            outs.append(x)
        weights = torch.softmax(self.fusion_weights(torch.cat(outs, 1)), 1)
        return sum(weights[:, i:i + 1] * o for i, o in enumerate(outs))


class HourglassUnit(nn.Module):
    """Encoder-decoder over len(channels) scales; returns its features at every scale (fine to coarse)."""

    def __init__(self, channels: Sequence[int], norm: Callable):
        super().__init__()
        self.down = nn.ModuleList(conv_norm_act(channels[i], channels[i + 1], norm, 2)
                                  for i in range(len(channels) - 1))
        self.up = nn.ModuleList(up_conv(channels[i + 1], channels[i], norm) for i in range(len(channels) - 1))

    def forward(self, x: Tensor, previous: list[Tensor] | None) -> list[Tensor]:
        enc = [x]
        for i, down in enumerate(self.down):
            y = down(enc[-1])
            enc.append(y + previous[i + 1] if previous is not None else y)
        out = [enc[-1]]
        for i in reversed(range(len(self.up))):
            out.insert(0, self.up[i](out[0]) + enc[i])
        return out


class RigNet(nn.Module):
    """Output: ``pred`` (m)."""

    size_multiple = 16

    def __init__(self, width: float = 1.0, hourglasses: int = 2, repeats: int = 2, blocks: int = 2,
                 norm: str = "batch", depth_scale: float = 10.0):
        super().__init__()
        nf = make_norm(norm)
        self.depth_scale = float(depth_scale)
        chans = scaled((32, 64, 128, 256, 256), width)
        self.image_stem = conv_norm_act(3, chans[0], nf)
        self.hourglasses = nn.ModuleList(HourglassUnit(chans, nf) for _ in range(hourglasses))
        self.depth_stem = nn.Sequential(nn.Conv2d(1, chans[0], 3, padding=1), nn.ReLU(inplace=True))
        self.depth_stages = nn.ModuleList(resnet_stage(chans[max(0, i - 1)], c, blocks, 1 if i == 0 else 2, nf)
                                          for i, c in enumerate(chans))
        self.guidance = nn.ModuleList(RepetitiveGuidance(c, c, repeats, nf) for c in chans)
        self.decoder = nn.ModuleList(up_conv(chans[i + 1], chans[i], nf) for i in range(len(chans) - 1))
        self.head = nn.Sequential(conv_norm_act(chans[0], chans[0], nf), nn.Conv2d(chans[0], 1, 3, padding=1))

    def forward(self, sample: dict) -> dict:
        rgb, sparse = check_rgbd(sample, "RigNet", self.size_multiple)
        guide = None
        x = self.image_stem(rgb)
        for unit in self.hourglasses:
            guide = unit(x if guide is None else guide[0], guide)
        d = self.depth_stem(sparse / self.depth_scale)
        skips = []
        for stage, rg, g in zip(self.depth_stages, self.guidance, guide):
            d = rg(stage(d), g)
            skips.append(d)
        for i in reversed(range(len(self.decoder))):
            d = self.decoder[i](d) + skips[i]
        pred = self.head(d) * self.depth_scale
        return {"pred": pred if self.training else pred.clamp_min(0.0)}


register_sizes("rignet", RigNet, {}, {"width": 0.34, "blocks": 1},
               "RigNet (Yan et al.): repetitive hourglass image branch + repetitive guided depth branch")
