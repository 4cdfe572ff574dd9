"""FusionNet: Van Gansbeke, Neven, De Brabandere, Van Gool, "Sparse and noisy LiDAR completion with RGB
guidance and uncertainty", MVA 2019.

- Global branch: an ERFNet (Romera et al. 2018) on RGB + sparse depth. It outputs a global depth, a
  global confidence and a guidance map.
- Local branch: two stacked hourglasses on the sparse depth and the guidance map. Each outputs a
  depth residual chain and a confidence; the local depth is that of the last one.
- Fusion: a softmax over the two confidences per pixel weights the two depths, so the prediction is
  a convex combination of the global and the local depth at every pixel.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from eventdc.models.baselines.common import check_rgbd, register_sizes, scaled
from eventdc.models.encoders import conv_norm_act, make_norm


class Downsampler(nn.Module):
    """ERFNet downsampler: a strided 3×3 conv concatenated with a 2×2 max-pool of the input."""

    def __init__(self, c_in: int, c_out: int, norm):
        super().__init__()
        self.conv = nn.Conv2d(c_in, c_out - c_in, 3, 2, 1)
        self.pool = nn.MaxPool2d(2)
        self.post = nn.Sequential(norm(c_out), nn.ReLU(inplace=True))

    def forward(self, x: Tensor) -> Tensor:
        return self.post(torch.cat((self.conv(x), self.pool(x)), 1))


class NonBottleneck1d(nn.Module):
    """ERFNet residual block of factorised (3×1, 1×3) convs, the second pair dilated."""

    def __init__(self, c: int, dilation: int, norm):
        super().__init__()
        d = dilation
        self.body = nn.Sequential(
            nn.Conv2d(c, c, (3, 1), padding=(1, 0)), nn.ReLU(inplace=True),
            nn.Conv2d(c, c, (1, 3), padding=(0, 1)), norm(c), nn.ReLU(inplace=True),
            nn.Conv2d(c, c, (3, 1), padding=(d, 0), dilation=(d, 1)), nn.ReLU(inplace=True),
            nn.Conv2d(c, c, (1, 3), padding=(0, d), dilation=(1, d)), norm(c))

    def forward(self, x: Tensor) -> Tensor:
        return torch.relu(self.body(x) + x)


def _up(c_in: int, c_out: int, norm) -> nn.Sequential:
    return nn.Sequential(nn.ConvTranspose2d(c_in, c_out, 3, 2, 1, output_padding=1), norm(c_out),
                         nn.ReLU(inplace=True))


class ERFNet(nn.Module):
    """ERFNet encoder-decoder (output stride 8) with ``c_out`` full-resolution output channels."""

    def __init__(self, c_in: int, c_out: int, width: float, norm):
        super().__init__()
        c1, c2, c3 = scaled((16, 64, 128), width)
        layers = [Downsampler(c_in, max(c1, c_in + 1), norm)]
        c1 = max(c1, c_in + 1)
        layers += [Downsampler(c1, c2, norm)] + [NonBottleneck1d(c2, 1, norm) for _ in range(5)]
        layers += [Downsampler(c2, c3, norm)] + [NonBottleneck1d(c3, d, norm) for _ in range(2) for d in (2, 4, 8, 16)]
        self.encoder = nn.Sequential(*layers)
        self.decoder = nn.Sequential(_up(c3, c2, norm), NonBottleneck1d(c2, 1, norm), NonBottleneck1d(c2, 1, norm),
                                     _up(c2, c1, norm), NonBottleneck1d(c1, 1, norm), NonBottleneck1d(c1, 1, norm),
                                     nn.ConvTranspose2d(c1, c_out, 2, 2))

    def forward(self, x: Tensor) -> Tensor:
        return self.decoder(self.encoder(x))


class Hourglass(nn.Module):
    """Two strided convs down, two transposed convs up, with additive skips (PSMNet-style)."""

    def __init__(self, c: int, norm):
        super().__init__()
        self.down1 = nn.Sequential(conv_norm_act(c, 2 * c, norm, 2), conv_norm_act(2 * c, 2 * c, norm))
        self.down2 = nn.Sequential(conv_norm_act(2 * c, 2 * c, norm, 2), conv_norm_act(2 * c, 2 * c, norm))
        self.up2 = nn.Sequential(nn.ConvTranspose2d(2 * c, 2 * c, 3, 2, 1, output_padding=1, bias=False),
                                 norm(2 * c))
        self.up1 = nn.Sequential(nn.ConvTranspose2d(2 * c, c, 3, 2, 1, output_padding=1, bias=False), norm(c))

    def forward(self, x: Tensor) -> Tensor:
        d1 = self.down1(x)
        d2 = self.down2(d1)
        u2 = torch.relu(self.up2(d2) + d1)
        return torch.relu(self.up1(u2) + x)


class FusionNet(nn.Module):
    """Output: ``pred`` (m), ``global_pred``/``local_pred`` (m), ``global_confidence``/``local_confidence``
    (softmax weights, summing to 1 per pixel)."""

    size_multiple = 8

    def __init__(self, width: float = 1.0, local_channels: int = 32, hourglasses: int = 2, norm: str = "batch",
                 depth_scale: float = 10.0):
        super().__init__()
        nf = make_norm(norm)
        self.depth_scale = float(depth_scale)
        self.global_net = ERFNet(4, 3, width, nf)  # depth, confidence, guidance
        c = scaled((local_channels,), width)[0]
        self.local_stem = conv_norm_act(2, c, nf)
        self.hourglasses = nn.ModuleList(Hourglass(c, nf) for _ in range(hourglasses))
        self.local_heads = nn.ModuleList(nn.Sequential(conv_norm_act(c, c, nf), nn.Conv2d(c, 2, 3, padding=1))
                                         for _ in range(hourglasses))

    def forward(self, sample: dict) -> dict:
        rgb, sparse = check_rgbd(sample, "FusionNet", self.size_multiple)
        s = sparse / self.depth_scale
        g = self.global_net(torch.cat((rgb, s), 1))
        global_depth, global_conf, guidance = g[:, :1], g[:, 1:2], g[:, 2:3]
        x = self.local_stem(torch.cat((s, guidance), 1))
        local_depth = 0.0
        for hourglass, head in zip(self.hourglasses, self.local_heads):
            x = hourglass(x)
            out = head(x)
            local_depth, local_conf = local_depth + out[:, :1], out[:, 1:2]  # later hourglasses refine
        weights = torch.softmax(torch.cat((global_conf, local_conf), 1), 1)
        global_m, local_m = global_depth * self.depth_scale, local_depth * self.depth_scale
        pred = weights[:, :1] * global_m + weights[:, 1:] * local_m
        if not self.training:
            pred = pred.clamp_min(0.0)
        return {"pred": pred, "global_pred": global_m, "local_pred": local_m,
                "global_confidence": weights[:, :1], "local_confidence": weights[:, 1:]}


register_sizes("fusionnet", FusionNet, {}, {"width": 0.64},
               "FusionNet (Van Gansbeke et al.): global ERFNet + local hourglasses, confidence fusion")
