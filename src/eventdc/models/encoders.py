"""Multi-scale encoders, exposed stage by stage so that EventDC can fuse between stages.

An encoder is an ``nn.ModuleList`` of stages plus ``channels`` and ``strides`` (cumulative, relative to
the input). Stage 0 includes the stem.
"""

from __future__ import annotations

from typing import Callable

import torch
from torch import Tensor, nn

from eventdc.errors import EventDCError

NORMS = ("batch", "group", "none")


def make_norm(kind: str) -> Callable[[int], nn.Module]:
    """Norm-layer factory. ``group`` (8 channels per group) gives batch-size-independent statistics."""
    if kind == "batch":
        return nn.BatchNorm2d
    if kind == "group":
        return lambda c: nn.GroupNorm(max(1, c // 8), c)
    if kind == "none":
        return lambda c: nn.Identity()
    raise EventDCError(f"unknown norm {kind!r} (choose from {', '.join(NORMS)})")


def conv_norm_act(c_in: int, c_out: int, norm: Callable, stride: int = 1, act: bool = True) -> nn.Sequential:
    layers = [nn.Conv2d(c_in, c_out, 3, stride, 1, bias=False), norm(c_out)]
    if act:
        layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)


class BasicBlock(nn.Module):
    """ResNet basic block (two 3x3 convs and an identity or 1x1 shortcut)."""

    def __init__(self, c_in: int, c_out: int, stride: int, norm: Callable):
        super().__init__()
        self.body = nn.Sequential(conv_norm_act(c_in, c_out, norm, stride), conv_norm_act(c_out, c_out, norm, act=False))
        self.shortcut = (nn.Identity() if stride == 1 and c_in == c_out else
                         nn.Sequential(nn.Conv2d(c_in, c_out, 1, stride, bias=False), norm(c_out)))

    def forward(self, x: Tensor) -> Tensor:
        return torch.relu(self.body(x) + self.shortcut(x))


class Encoder(nn.ModuleList):
    def __init__(self, stages: list[nn.Module], channels: list[int], strides: list[int]):
        super().__init__(stages)
        self.channels, self.strides = list(channels), list(strides)


def resnet_encoder(in_channels: int, channels: tuple[int, ...], strides: tuple[int, ...], blocks: int,
                   norm: Callable, stem_norm: bool = True, stem_stride: int = 1) -> Encoder:
    """Stem conv, then one stage of ``blocks`` basic blocks per entry of ``channels``/``strides``.

    ``stem_norm=False`` drops the stem's normalisation (the depth encoder: sparse input has mostly
    zeros, and normalising it mixes the measured and the missing pixels' statistics).
    ``stem_stride=2`` halves the resolution before the first stage (real-time variants).
    """
    stem = conv_norm_act(in_channels, channels[0], norm if stem_norm else make_norm("none"), stem_stride)
    stages, c_prev, cumulative, out_strides = [], channels[0], stem_stride, []
    for i, (c, s) in enumerate(zip(channels, strides)):
        blocks_ = [BasicBlock(c_prev if j == 0 else c, c, s if j == 0 else 1, norm) for j in range(blocks)]
        stages.append(nn.Sequential(stem, *blocks_) if i == 0 else nn.Sequential(*blocks_))
        c_prev, cumulative = c, cumulative * s
        out_strides.append(cumulative)
    return Encoder(stages, list(channels), out_strides)


def effb0_encoder(in_channels: int) -> Encoder:
    """torchvision EfficientNet-B0 features (no pretrained weights), regrouped into 5 stages.

    Stages end at strides 2/4/8/16/32 with 16/24/40/112/320 channels; the first conv takes
    ``in_channels``. Its BatchNorms stay (the architecture is used as published).
    """
    from torchvision.models import efficientnet_b0

    features = efficientnet_b0(weights=None).features
    first = features[0][0]
    features[0][0] = nn.Conv2d(in_channels, first.out_channels, first.kernel_size, first.stride,
                               first.padding, bias=False)
    groups = [[0, 1], [2], [3], [4, 5], [6, 7]]
    stages = [nn.Sequential(*(features[i] for i in g)) for g in groups]
    return Encoder(stages, [16, 24, 40, 112, 320], [2, 4, 8, 16, 32])
