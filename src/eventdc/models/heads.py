"""EventDC's residual head (ours, beyond the paper): full-resolution guidance, a correction over a
closest-depth fill, a learned trust in each LiDAR point, optional convex propagation, and an optional
motion fill (the closest LiDAR point where the head sees a moving object).

Why: a head that regresses depth from a strided decoder cannot reproduce the depth it is given, and
bilinear upsampling of a 1/4-resolution map blurs every object edge. Here the measured depth reaches
the output through the fill and the confidence-weighted replacement, and the only learned quantities
at full resolution are a log-depth correction, a per-point confidence, propagation weights and a
moving-object probability, all predicted from the image, the events and the sparse depth at full resolution. docs/model.md.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from eventdc.models.encoders import BasicBlock, make_norm
from eventdc.models.propagation import (channel_softmax, closest_in_window, convex_propagate, depth_fill,
                                        image_gradient, integrate_gradients, move_points)
from eventdc.ops.dispatch import tracing

# Initial trust in a LiDAR point: sigmoid(3) = 0.95, so measured points start (almost) kept.
LIDAR_TRUST_INIT = 3.0
# Initial weight of the pixel's own initial depth in propagation (softmax logit; neighbours 0).
CENTRE_LOGIT_INIT = 3.0
# Initial misalignment probability of a point: sigmoid(-4) = 0.018, below any sensible gate.
MISALIGNMENT_INIT = -4.0
# Initial probability that a pixel is on a moving object (motion_fill): sigmoid(-3) = 0.047, so the
# head starts (almost) as without the option.
MOVING_INIT = -3.0
# The deskew's image velocity is predicted in px per 10 ms (the sweep crosses the image in about 25 ms).
DESKEW_VELOCITY_UNIT_S = 0.01
# Initial pull of the depth integration towards the propagated depth (softplus logit: weight 3.05,
# against the gradient term's 4 neighbour differences per pixel), so that it starts as a mild smoothing.
INTEGRATION_WEIGHT_INIT = 3.0
MAX_LOG_CORRECTION = 4.0  # |log(depth / fill)| at most this (a factor of e^4 = 55)
MIN_DEPTH_UNITS = 1e-4  # floor of the output, in network units: strictly positive depth


def fill_inputs(sparse_units: Tensor, fill: str = "closest") -> tuple[Tensor, Tensor, Tensor]:
    """(fill, has_points, validity) of sparse depth in network units, all B×1×H×W or B×1×1×1; ``fill``
    names :func:`~eventdc.models.propagation.depth_fill`'s kind."""
    fill, has_points = depth_fill(sparse_units, fill)
    return fill, has_points, (sparse_units > 0).to(sparse_units.dtype)


# Output-row parity a of a 4x4 stride-2 transposed conv with padding 1 reads input rows m - 1 + a and
# m + a, through these kernel rows (the same for columns).
_PARITY_TAPS = ((3, 1), (2, 0))


def transposed_conv4x4_s2(x: Tensor, conv: nn.ConvTranspose2d) -> Tensor:
    """``conv(x)`` (a 4x4 stride-2 transposed conv with padding 1: B×C×h×w -> B×C'×2h×2w), computed as
    one 2x2 conv that gives the four output parities side by side, then interleaved. The same sums,
    and much faster on a CPU: PyTorch's and ONNX Runtime's transposed convs scatter overlapping
    windows (col2im), and this one was the slowest op of eventdc-tiny (BENCHMARKS.md)."""
    if (conv.kernel_size, conv.stride, conv.padding, conv.output_padding, conv.dilation, conv.groups) != (
            (4, 4), (2, 2), (1, 1), (0, 0), (1, 1), 1):
        raise ValueError(f"transposed_conv4x4_s2 computes a 4x4 stride-2 padding-1 transposed conv, got {conv}")
    w, bias = conv.weight, conv.bias  # C×C'×4×4
    c_out, (h, wd) = w.shape[1], x.shape[-2:]
    kernels = [w[:, :, list(_PARITY_TAPS[a])][..., list(_PARITY_TAPS[b])].transpose(0, 1)
               for a in (0, 1) for b in (0, 1)]  # per parity (a, b): C'×C×2×2
    y = F.conv2d(x, torch.cat(kernels), None if bias is None else bias.repeat(4), padding=1)  # 4C'×(h+1)×(w+1)
    parities = ((0, 0), (0, 1), (1, 0), (1, 1))
    planes = [y[:, i * c_out:(i + 1) * c_out, a:a + h, b:b + wd] for i, (a, b) in enumerate(parities)]
    if tracing():  # ONNX has no strided write; two interleaving concats are fast in ONNX Runtime
        rows = [torch.stack(planes[i:i + 2], -1).reshape(x.shape[0], c_out, h, 2 * wd) for i in (0, 2)]
        return torch.stack(rows, -2).reshape(x.shape[0], c_out, 2 * h, 2 * wd)
    out = y.new_empty(x.shape[0], c_out, 2 * h, 2 * wd)
    for plane, (a, b) in zip(planes, parities):
        out[:, :, a::2, b::2] = plane
    return out


class GuideStem(nn.Module):
    """Guidance features from [RGB, events, sparse, validity, fill] at full resolution, computed at half
    resolution: a 4x4 stride-2 conv sees every pixel of its 2x2 cell and a one-pixel ring, so no pixel
    is averaged away, and one wide conv at H/2 is much faster on a CPU than a narrow one at H (and than
    a space-to-depth packing, which ONNX Runtime runs as a slow 6-D transpose)."""

    def __init__(self, in_channels: int, channels: int):
        super().__init__()
        self.conv = nn.Sequential(nn.Conv2d(in_channels, channels, 4, 2, 1), nn.ReLU(inplace=True))
        # Zero input planes (and zero weights) up to a multiple of 8 channels: the same sums, but oneDNN
        # and ONNX Runtime ran a conv over 16 channels markedly faster than over eventdc-tiny's 13.
        self.zero_planes = -in_channels % 8

    def forward(self, inputs: list[Tensor]) -> Tensor:
        """The full-resolution inputs (each B×c×H×W), concatenated in order -> B×g×H/2×W/2."""
        conv = self.conv[0]
        weight = conv.weight
        if self.zero_planes:
            # x * 0, not zeros_like: ONNX export would fold that into a constant of the input's size.
            inputs = [*inputs, (inputs[0][:, :1] * 0).expand(-1, self.zero_planes, -1, -1)]
            weight = torch.cat((weight, weight.new_zeros(weight.shape[0], self.zero_planes, *weight.shape[2:])), 1)
        return torch.relu(F.conv2d(torch.cat(inputs, 1), weight, conv.bias, conv.stride, conv.padding))


class ResidualHead(nn.Module):
    """Decoder feature (B×C×H/s×W/s, s = 2 or 4) + guidance -> depth (B×1×H×W, network units).

    ``pred = propagate(replace(fill · exp(r), sparse, trust))``. The correction ``r``, the LiDAR trust
    and the propagation weights are predicted per full-resolution pixel (a depth-to-space of half-
    resolution features) from the decoder feature and the guidance. Without points in an image,
    ``softplus(r)`` replaces ``fill · exp(r)``. ``lidar_trust=False`` keeps every LiDAR point as is.
    ``misalignment_gate=τ > 0`` adds a per-point probability that the point is misaligned (trained by
    the loss's ``L_mis`` against the GT) and drops the points above τ before the fill, the blend and
    the propagation anchors, so that a moving object's displaced return does not spread.
    ``point_fallback=k > 0``: at a measured pixel the correction starts from the closest point of its
    k×k window instead of the point itself, so that distrusting a point means taking its nearest
    neighbour's depth (IP-Basic's rule, which a moving object's far misaligned returns lose to).
    ``motion_fill=k > 0`` adds a per-pixel probability ``a`` that the pixel is on a moving object
    (trained by the loss's ``L_moving`` against the motion masks) and, last, blends by ``a`` the
    closest point of the pixel's k×k window into the depth: on a moving object the sweep has left
    background returns where the object now is, and the closest point is the object's (IP-Basic's
    rule: on cpu-bench v2 the lowest moving-object error and the highest elsewhere; docs/model.md).
    ``motion_fill=(k1, k2, ...)`` blends instead a per-pixel softmax mixture of the windows' closest
    points (one more logit per window), so that the window can grow with how far the object moved.
    ``integration_steps=n > 0`` adds, after the propagation, OGNI-DC's depth integration: n conjugate-
    gradient steps towards the depth whose gradients are the head's predicted (g_x, g_y), pulled towards
    the depth so far by a learned per-pixel weight (ours in this head; docs/model.md).
    ``integration_residual=True`` predicts (g_x, g_y) as a correction of the propagated depth's own
    gradients, so that the integration starts as the identity instead of smoothing every depth edge.
    ``blocks=n > 0`` deepens the head by n basic blocks at H/2 (``norm`` builds their normalisation).
    ``deskew_max_px=m > 0`` adds a per-pixel image velocity; each LiDAR point moves by it times the
    time from its capture to the image (``sparse_time``), at most ``m`` px (a smooth bound), to where
    its surface is at the image instant, before the replacement, the propagation anchors and the
    motion fill (trained by the loss's ``L_deskew`` against the data engine's ``lidar_motion``).
    ``velocity_branch=True`` predicts that velocity with layers of its own (a 3x3 conv at H/2 and its own
    output layer, on the same decoder feature and guidance) instead of two channels of the shared output.
    ``velocity_pooling=k > 0`` blends into each pixel's velocity a confidence-weighted mean of the
    velocities of its k×k window (a normalised box filter, two more output channels: the confidence and
    the blend), so that a point far from any event can take the velocity its object's edges show.
    """

    def __init__(self, decoder_channels: int, guide_channels: int, propagation_steps: int = 0,
                 lidar_trust: bool = True, misalignment_gate: float = 0.0, point_fallback: int = 0,
                 motion_fill: int | tuple[int, ...] = 0, deskew_max_px: float = 0.0, fill: str = "closest",
                 propagation_dilations: tuple[int, ...] = (1,), blocks: int = 0, norm=None,
                 integration_steps: int = 0, integration_residual: bool = False, velocity_branch: bool = False,
                 velocity_pooling: int = 0):
        super().__init__()
        self.propagation_dilations = tuple(int(d) for d in propagation_dilations)
        self.fill = fill  # depth_fill's kind, to refill after the misalignment gate
        self.deskew_max_px = float(deskew_max_px)
        self.velocity_branch = bool(velocity_branch) and self.deskew_max_px > 0
        self.velocity_pooling = int(velocity_pooling) if self.deskew_max_px > 0 else 0
        g = guide_channels
        self.propagation_steps = int(propagation_steps)
        self.integration_steps = int(integration_steps)
        self.integration_residual = bool(integration_residual)
        self.lidar_trust = bool(lidar_trust)
        self.misalignment_gate = float(misalignment_gate)
        self.point_fallback = int(point_fallback)
        windows = tuple(motion_fill) if isinstance(motion_fill, (list, tuple)) else (int(motion_fill),)
        self.motion_windows = tuple(int(k) for k in windows if k)
        # Channels: correction, [trust], [misalignment], [moving, window logits if several], [2 velocity, unless
        # velocity_branch], [pooling confidence, pooling blend], [2 depth gradients, integration weight],
        # [9 propagation logits].
        n_windows = len(self.motion_windows)
        self.n_out = (1 + int(self.lidar_trust) + int(self.misalignment_gate > 0) + int(n_windows > 0)
                      + (n_windows if n_windows > 1 else 0) + (2 if self._shared_velocity else 0)
                      + (2 if self.velocity_pooling else 0)
                      + (3 if self.integration_steps else 0) + (9 if self.propagation_steps else 0))
        self.lateral = nn.Conv2d(decoder_channels, g, 1)
        norm = norm or make_norm("batch")
        self.body = nn.Sequential(nn.Conv2d(g, g, 3, padding=1), nn.ReLU(inplace=True),
                                  *(BasicBlock(g, g, 1, norm) for _ in range(int(blocks))))
        # Per full-resolution pixel from its 2x2 neighbourhood of H/2 cells (a 4x4 stride-2 transposed
        # conv: the depth-to-space of a 2x2 conv, in one op).
        self.out = nn.ConvTranspose2d(g, self.n_out, 4, 2, 1)
        nn.init.zeros_(self.out.weight)  # at initialisation: the fill, the LiDAR kept, little propagation
        if self.velocity_branch:
            self.velocity_body = nn.Sequential(nn.Conv2d(g, g, 3, padding=1), nn.ReLU(inplace=True))
            self.velocity_out = nn.ConvTranspose2d(g, 2, 4, 2, 1)
            nn.init.zeros_(self.velocity_out.weight)  # the deskew starts as the identity
            nn.init.zeros_(self.velocity_out.bias)
        with torch.no_grad():
            self.out.bias.zero_()
            if self.lidar_trust:
                self.out.bias[1] = LIDAR_TRUST_INIT
            if self.misalignment_gate > 0:
                self.out.bias[1 + int(self.lidar_trust)] = MISALIGNMENT_INIT
            if self.motion_fill:
                self.out.bias[self._moving_channel] = MOVING_INIT
            if self.propagation_steps:
                self.out.bias[-9] = CENTRE_LOGIT_INIT
            if self.integration_steps:
                self.out.bias[self._integration_channel + 2] = INTEGRATION_WEIGHT_INIT

    @property
    def motion_fill(self) -> bool:
        return bool(self.motion_windows)

    @property
    def _moving_channel(self) -> int:
        return 1 + int(self.lidar_trust) + int(self.misalignment_gate > 0)

    @property
    def _velocity_channel(self) -> int:
        n_windows = len(self.motion_windows)
        return self._moving_channel + int(n_windows > 0) + (n_windows if n_windows > 1 else 0)

    @property
    def _shared_velocity(self) -> bool:
        """The velocity as two channels of the shared output layer (not its own branch)."""
        return self.deskew_max_px > 0 and not self.velocity_branch

    @property
    def _pooling_channel(self) -> int:
        return self._velocity_channel + (2 if self._shared_velocity else 0)

    @property
    def _integration_channel(self) -> int:
        return self._pooling_channel + (2 if self.velocity_pooling else 0)

    def forward(self, decoded: Tensor, guide: Tensor, sparse: Tensor, fill: Tensor,
                has_points: Tensor, sparse_time: Tensor | None = None) -> dict[str, Tensor]:
        if decoded.shape[-2:] != guide.shape[-2:]:
            decoded = F.interpolate(decoded, size=guide.shape[-2:], mode="bilinear", align_corners=False)
        features = self.lateral(decoded) + guide  # B×g×H/2×W/2
        x = self.body(features)
        out = transposed_conv4x4_s2(x, self.out)  # B×n_out×H×W: self.out(x)
        # A smooth bound: a hard clamp has no gradient once saturated and traps the pixel there.
        correction = MAX_LOG_CORRECTION * torch.tanh(out[:, :1] / MAX_LOG_CORRECTION)
        measured = (sparse > 0).to(sparse.dtype)
        result = {}
        if self.deskew_max_px > 0:
            k, bound = self._velocity_channel, self.deskew_max_px
            velocity = (transposed_conv4x4_s2(self.velocity_body(features), self.velocity_out)
                        if self.velocity_branch else out[:, k:k + 2])  # B×2×H×W, px per 10 ms
            if self.velocity_pooling:
                k = self._pooling_channel
                velocity = pool_velocity(velocity, out[:, k:k + 1], out[:, k + 1:k + 2], self.velocity_pooling)
            displacement = velocity * (-sparse_time / DESKEW_VELOCITY_UNIT_S)  # B×2×H×W px
            displacement = bound * torch.tanh(displacement / bound) * measured
            result["lidar_displacement"] = displacement
            sparse = move_points(sparse, displacement.detach())
            measured = (sparse > 0).to(sparse.dtype)
        if self.misalignment_gate > 0:
            k = 1 + int(self.lidar_trust)
            misaligned = torch.sigmoid(out[:, k:k + 1]) * measured
            result["misalignment"] = misaligned
            # A hard gate, so no gradient through it: the probability learns from L_mis alone.
            measured = measured * (misaligned.detach() <= self.misalignment_gate).to(sparse.dtype)
            sparse = sparse * measured
            fill, has_points = depth_fill(sparse, self.fill)
        trust = torch.sigmoid(out[:, 1:2]) * measured if self.lidar_trust else measured
        if self.point_fallback:
            fill = torch.where(measured > 0, closest_in_window(sparse, self.point_fallback), fill)
        initial = has_points * fill * torch.exp(correction) + (1 - has_points) * F.softplus(out[:, :1])
        initial = (1 - trust) * initial + trust * sparse
        result["initial"], result["lidar_trust"] = initial, trust
        depth = initial
        if self.propagation_steps:
            depth = convex_propagate(initial, out[:, -9:], self.propagation_steps, sparse, trust,
                                     self.propagation_dilations)
        if self.integration_steps:
            # OGNI-DC's integration of predicted depth gradients, anchored to the depth so far by a learned
            # per-pixel weight: between LiDAR rows a surface's depth follows its gradients, not a fill's cells.
            k = self._integration_channel
            weight = F.softplus(out[:, k + 2:k + 3])
            gx, gy = out[:, k:k + 1], out[:, k + 1:k + 2]
            if self.integration_residual:
                # Zero predicted gradients then reproduce the depth's own, so the solve starts at the depth.
                own_x, own_y = image_gradient(depth)
                gx, gy = own_x + gx, own_y + gy
            depth = integrate_gradients(gx, gy, depth, weight, depth, self.integration_steps)
        if self.motion_fill:
            # Last, so that neither the correction nor the propagation spreads a moving object's
            # background returns back over it. A pixel without a point in its window keeps its depth.
            k = self._moving_channel
            moving = torch.sigmoid(out[:, k:k + 1])
            closest = [closest_in_window(sparse, size) for size in self.motion_windows]
            closest = [torch.where(c > 0, c, depth) for c in closest]
            if len(closest) == 1:
                target = closest[0]
            else:
                weights = channel_softmax(out[:, k + 1:k + 1 + len(closest)])
                target = sum(weights[:, i:i + 1] * c for i, c in enumerate(closest))
                result["motion_window_weights"] = weights
            depth = (1 - moving) * depth + moving * target
            result["moving"] = moving
        result["depth"] = depth.clamp_min(MIN_DEPTH_UNITS)
        return result


def pool_velocity(velocity: Tensor, confidence_logit: Tensor, blend_logit: Tensor, window: int) -> Tensor:
    """``(1 - b) · v + b · box(c · v) / box(c)`` over k×k windows (B×2×H×W), with ``c = sigmoid(confidence)``
    and ``b = sigmoid(blend)``: a normalised convolution, whose zero padding cancels in the ratio. The box
    sums are two depthwise 1-D convs of ones (at 320x256, 7x faster than avg_pool2d on CPU)."""
    confidence, blend = torch.sigmoid(confidence_logit), torch.sigmoid(blend_logit)
    weighted = torch.cat((confidence * velocity, confidence), 1)  # B×3×H×W
    pad = window // 2
    weighted = F.conv2d(weighted, weighted.new_ones(3, 1, window, 1), padding=(pad, 0), groups=3)
    weighted = F.conv2d(weighted, weighted.new_ones(3, 1, 1, window), padding=(0, pad), groups=3)
    pooled = weighted[:, :2] / weighted[:, 2:].clamp_min(1e-6)
    return (1 - blend) * velocity + blend * pooled
