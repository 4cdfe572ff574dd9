"""Pieces shared by the learned baselines: input checks, width scaling, an RGB-D ResNet U-Net, registration.

Every baseline takes the common sample dict (``rgb`` B×3×H×W in [0, 1], ``sparse`` B×1×H×W in m; ``K``
and ``events`` are accepted and ignored: these are RGB-D methods) and returns at least ``pred``.
Depth enters the networks divided by ``depth_scale`` (metres per unit) and leaves multiplied by it, so
that initial activations are O(1) whatever the scene's range.
"""

from __future__ import annotations

from typing import Callable, Sequence

import torch
from torch import Tensor, nn

from eventdc.errors import EventDCError
from eventdc.models.encoders import BasicBlock, conv_norm_act, make_norm
from eventdc.models.registry import register_model


def scaled(channels: Sequence[int], width: float, minimum: int = 4) -> tuple[int, ...]:
    """Channel counts times the width multiplier, at least ``minimum`` each."""
    if width <= 0:
        raise EventDCError(f"width must be positive, got {width}")
    return tuple(max(minimum, int(round(c * width))) for c in channels)


def check_rgbd(sample: dict, name: str, multiple: int = 1) -> tuple[Tensor, Tensor]:
    """``rgb`` and ``sparse`` of the sample, after checking keys, shapes and the size multiple."""
    for key in ("rgb", "sparse"):
        if key not in sample:
            raise EventDCError(f"{name} input has no {key!r} (got keys: {', '.join(sorted(sample))})")
    rgb, sparse = sample["rgb"], sample["sparse"]
    if rgb.dim() != 4 or rgb.shape[1] != 3:
        raise EventDCError(f"{name} input 'rgb' has shape {tuple(rgb.shape)}, expected B×3×H×W")
    b, _, h, w = rgb.shape
    if tuple(sparse.shape) != (b, 1, h, w):
        raise EventDCError(f"{name} input 'sparse' has shape {tuple(sparse.shape)}, expected {(b, 1, h, w)}")
    if h % multiple or w % multiple:
        raise EventDCError(f"{name} needs H and W to be multiples of {multiple}, got {h}x{w}; pad the input "
                           f"(eventdc.infer pads and crops back automatically)")
    return rgb, sparse


def resnet_stage(c_in: int, c_out: int, blocks: int, stride: int, norm: Callable) -> nn.Sequential:
    """``blocks`` ResNet basic blocks, the first one strided (ResNet-18/34 layer)."""
    return nn.Sequential(*(BasicBlock(c_in if i == 0 else c_out, c_out, stride if i == 0 else 1, norm)
                           for i in range(blocks)))


def up_conv(c_in: int, c_out: int, norm: Callable) -> nn.Sequential:
    """3×3 stride-2 transposed conv, norm, ReLU: doubles the resolution exactly."""
    return nn.Sequential(nn.ConvTranspose2d(c_in, c_out, 3, 2, 1, output_padding=1, bias=False), norm(c_out),
                         nn.ReLU(inplace=True))


class RGBDUNet(nn.Module):
    """The S2D backbone (Ma et al., ICRA'19): separate RGB and depth stems, ResNet stages, and a decoder
    of transposed convs with concatenated skips back to full resolution.

    ``channels`` = (stem, layer1, layer2, layer3, layer4); the encoder ends with one more strided conv
    ("conv6") of ``channels[-1]`` channels, so the output stride is 16 and H, W must be multiples of 16.
    ``forward`` returns the decoder features from coarse to fine; the last one is at full resolution
    with ``out_channels`` channels; ``encode_decode`` also returns the encoder's, fine to coarse.
    """

    size_multiple = 16

    def __init__(self, channels: Sequence[int] = (64, 64, 128, 256, 512), blocks: Sequence[int] = (3, 4, 6, 3),
                 norm: str = "batch", rgb_in: int = 3, depth_in: int = 1):
        super().__init__()
        if len(channels) != 5 or len(blocks) != 4:
            raise EventDCError(f"RGBDUNet needs 5 channel counts and 4 block counts, got {channels}, {blocks}")
        nf = make_norm(norm)
        c0 = channels[0]
        c_depth = max(1, c0 // 4)  # S2D: 16 of the 64 stem channels for depth, 48 for RGB
        self.rgb_stem = conv_norm_act(rgb_in, c0 - c_depth, nf)
        self.depth_stem = nn.Sequential(nn.Conv2d(depth_in, c_depth, 3, 1, 1), nn.ReLU(inplace=True))
        strides = (1, 2, 2, 2)
        c_prev, layers = c0, []
        for c, n, s in zip(channels[1:], blocks, strides):
            layers.append(resnet_stage(c_prev, c, n, s, nf))
            c_prev = c
        self.layers = nn.ModuleList(layers)
        self.conv6 = conv_norm_act(c_prev, c_prev, nf, stride=2)
        # Decoder: each step upsamples and concatenates the encoder feature of that resolution.
        skips = [channels[4], channels[3], channels[2]]  # at strides 8, 4, 2
        ups, c_dec = [], c_prev
        dec = [channels[3], channels[2], channels[1], channels[1]]
        for c_out, c_skip in zip(dec, skips + [c0 + channels[1]]):
            ups.append(up_conv(c_dec, c_out, nf))
            c_dec = c_out + c_skip
        self.ups = nn.ModuleList(ups)
        self.out_channels = c_dec
        self.encoder_channels = (c0 + channels[1], channels[2], channels[3], channels[4], c_prev)

    def forward(self, rgb: Tensor, depth: Tensor) -> list[Tensor]:
        return self.encode_decode(rgb, depth)[1]

    def encode_decode(self, rgb: Tensor, depth: Tensor) -> tuple[list[Tensor], list[Tensor]]:
        """(encoder features at strides 1..16, decoder features at strides 8..1)."""
        x = torch.cat((self.rgb_stem(rgb), self.depth_stem(depth)), 1)
        feats = [x]
        for layer in self.layers:
            feats.append(layer(feats[-1]))
        # feats: stem (s1), layer1 (s1), layer2 (s2), layer3 (s4), layer4 (s8)
        enc = [torch.cat(feats[:2], 1), feats[2], feats[3], feats[4]]
        x = bottleneck = self.conv6(feats[4])
        out = []
        for up, skip in zip(self.ups, reversed(enc)):
            x = torch.cat((up(x), skip), 1)
            out.append(x)
        return enc + [bottleneck], out


def register_sizes(name: str, factory: Callable[..., nn.Module], paper: dict, cpu: dict,
                   description: str) -> None:
    """Register ``name`` (paper size) and ``name-cpu`` (about eventdc-tiny's 1 M parameters)."""
    def make(base: dict) -> Callable[..., nn.Module]:
        return lambda **overrides: factory(**{**base, **overrides})

    register_model(name, f"{description} (paper size)", options=factory)(make(paper))
    register_model(f"{name}-cpu", f"{description} (CPU size, ~1 M parameters)", options=factory)(make(cpu))


def sparse_mask(sparse: Tensor) -> Tensor:
    return (sparse > 0).to(sparse.dtype)
