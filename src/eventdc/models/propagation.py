"""Depth operations without weights that models share: the 3x3 neighbourhood, a closest-depth fill,
convex spatial propagation and OGNI-DC's depth integration. All of them trace to ONNX (pooling,
nearest upsampling, unfold, slices)."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from eventdc.ops.dispatch import numba_module, tracing


def neighbours_3x3(x: Tensor) -> Tensor:
    """The 8 neighbours of every pixel of ``x`` (B×1×H×W) as B×8×H×W, zero outside the image (CSPN's
    choice), in row-major order without the centre."""
    patches = F.unfold(x, 3, padding=1).view(x.shape[0], 9, *x.shape[-2:])
    return torch.cat((patches[:, :4], patches[:, 5:]), 1)


def _reciprocal_or_zero(x: Tensor) -> Tensor:
    """1/x where x > 0, else 0: depth to inverse depth and back, with 0 meaning "no point" both ways."""
    return torch.where(x > 0, 1.0 / x.clamp_min(1e-6), torch.zeros_like(x))


# How an empty pixel takes its depth from the cells of the pyramid above it (depth_fill).
FILLS = ("closest", "mean")
FILL_LEVELS = 5  # pyramid levels of depth_fill: cells up to 32 px wide


def depth_fill(sparse: Tensor, kind: str = "closest", levels: int = FILL_LEVELS) -> tuple[Tensor, Tensor]:
    """Dense depth from sparse depth (B×1×H×W, 0 = none), with no learned weights.

    A pyramid of 2x2 cells of the inverse depth, then coarse to fine each empty pixel takes its parent
    cell's value; cells still empty at the top level take the image's mean inverse depth there.
    ``kind="closest"``: a cell's value is its closest point (max-pools, as in IP-Basic's dilation of
    inverted depth), which keeps a foreground object whole and fattens it over the background beside
    it. ``kind="mean"``: the mean inverse depth of the cell's points (sums of values and counts), which
    splits the difference at a depth edge instead.
    Returns the fill (B×1×H×W, same unit as ``sparse``; 0 only for an image without points) and
    ``has_points`` (B×1×1×1, 1 where the image has at least one point).
    """
    if kind not in FILLS:
        raise ValueError(f"unknown fill {kind!r} (choose from {', '.join(FILLS)})")
    pyramid = [_reciprocal_or_zero(sparse)]
    if kind == "closest":
        for _ in range(levels):
            pyramid.append(F.max_pool2d(pyramid[-1], 2, ceil_mode=True))
    else:
        # Average pools of the values and of the occupancy: their ratio is the mean over a cell's points.
        sums, counts = pyramid[0], (sparse > 0).to(sparse.dtype)
        for _ in range(levels):
            sums, counts = F.avg_pool2d(sums, 2, ceil_mode=True), F.avg_pool2d(counts, 2, ceil_mode=True)
            pyramid.append(torch.where(counts > 0, sums / counts.clamp_min(1e-12), torch.zeros_like(sums)))
    top = pyramid[-1]
    occupied = (top > 0).to(top.dtype)
    count = occupied.sum((2, 3), keepdim=True)
    mean = top.sum((2, 3), keepdim=True) / count.clamp_min(1.0)
    filled = torch.where(top > 0, top, mean.expand_as(top))
    for finer in reversed(pyramid[:-1]):
        parent = F.interpolate(filled, scale_factor=2.0, mode="nearest")[..., :finer.shape[-2], :finer.shape[-1]]
        filled = torch.where(finer > 0, finer, parent)
    has_points = (count > 0).to(sparse.dtype)
    return _reciprocal_or_zero(filled), has_points


def fill_level(sparse: Tensor, levels: int = FILL_LEVELS) -> Tensor:
    """How far :func:`depth_fill` reaches for each pixel (B×1×H×W): 0 at a point, k where the pixel's
    smallest cell with a point is 2^k wide, ``levels + 1`` where even the top cell has none."""
    occupied = (sparse > 0).to(sparse.dtype)
    level, H, W = torch.zeros_like(sparse), *sparse.shape[-2:]
    for k in range(levels + 1):
        if k:
            occupied = F.max_pool2d(occupied, 2, ceil_mode=True)
        empty = 1 - F.interpolate(occupied, scale_factor=float(2 ** k), mode="nearest")[..., :H, :W]
        level = level + empty
    return level


def closest_depth_fill(sparse: Tensor, levels: int = FILL_LEVELS) -> tuple[Tensor, Tensor]:
    """:func:`depth_fill` with each cell's closest point."""
    return depth_fill(sparse, "closest", levels)


def closest_in_window(sparse: Tensor, size: int) -> Tensor:
    """The closest point of each pixel's ``size``×``size`` window of sparse depth (B×1×H×W, 0 = none;
    0 where the window has no point): a max-pool of the inverse depth."""
    return _reciprocal_or_zero(_window_max(_reciprocal_or_zero(sparse), size))


def _window_max(x: Tensor, size: int) -> Tensor:
    """The max of each pixel's size×size window of ``x`` >= 0 (B×1×H×W), zero outside the image: a
    row max then a column max, each of shifted views. The max_pool2d it equals is several times slower
    on a CPU (it also computes the argmax)."""
    r, (H, W) = size // 2, x.shape[-2:]
    padded = F.pad(x, (r, r, 0, 0))
    rows = padded[..., :W]
    for i in range(1, size):
        rows = torch.maximum(rows, padded[..., i:i + W])
    padded = F.pad(rows, (0, 0, r, r))
    out = padded[..., :H, :]
    for i in range(1, size):
        out = torch.maximum(out, padded[..., i:i + H, :])
    return out


def move_points(sparse: Tensor, displacement: Tensor) -> Tensor:
    """Sparse depth (B×1×H×W, 0 = none) with each point moved by its displacement (B×2×H×W px, x then y)
    to the nearest pixel, clamped to the image; where several land on one pixel the closest wins (a
    z-buffer as a max of inverse depth). No gradient reaches the displacement through the rounding."""
    B, _, H, W = sparse.shape
    xs = torch.arange(W, dtype=sparse.dtype, device=sparse.device).view(1, 1, 1, W)
    ys = torch.arange(H, dtype=sparse.dtype, device=sparse.device).view(1, 1, H, 1)
    u = torch.round(xs + displacement[:, :1]).clamp(0, W - 1)
    v = torch.round(ys + displacement[:, 1:2]).clamp(0, H - 1)
    target = (v * W + u).long().flatten(1)  # B×HW
    inverse = _reciprocal_or_zero(sparse).flatten(1)
    moved = torch.zeros_like(inverse).scatter_reduce(1, target, inverse, reduce="amax", include_self=True)
    return _reciprocal_or_zero(moved.view(B, 1, H, W))


def channel_softmax(logits: Tensor) -> Tensor:
    """Softmax over dim 1 of B×C×H×W. Written out while tracing: ONNX Runtime's Softmax over the channel
    axis of NCHW transposes the tensor twice (it cost more than all the propagation steps). Eagerly,
    torch.softmax is one pass and several times faster than the written-out form (equal to rounding)."""
    if not tracing():
        return torch.softmax(logits, 1)
    e = torch.exp(logits - logits.amax(1, keepdim=True))
    return e / e.sum(1, keepdim=True)


# The 8 neighbours in neighbours_3x3's order, as (row, column) offsets into a one-pixel-padded copy.
_SHIFTS = [(dy, dx) for dy in range(3) for dx in range(3) if (dy, dx) != (1, 1)]


def convex_propagate(initial: Tensor, logits: Tensor, iterations: int, anchor: Tensor | None = None,
                     anchor_weight: Tensor | None = None, dilations: tuple[int, ...] = (1,)) -> Tensor:
    """Spatial propagation whose every step is a convex combination (positive depths stay positive).

    ``logits`` (B×9×H×W): channel 0 is the weight of ``initial`` at the pixel, channels 1-8 those of
    the 8 neighbours of the current estimate, normalised by a softmax (NLSPN's form with CSPN's pull
    towards the initial depth). After each step ``anchor`` (e.g. the LiDAR depth) is blended back in
    with ``anchor_weight`` in [0, 1] (0 where there is no anchor); all B×1×H×W. Where no gradient is
    needed on a CPU, a fused numba kernel computes the same (``eventdc.ops.propagation_numba``).
    ``dilations``: step i reads the neighbours ``dilations[i % len(dilations)]`` pixels away (the same
    weights at every spacing), so that a few steps reach far into a hole of the LiDAR.
    """
    if not dilations or any(int(d) < 1 for d in dilations):
        raise ValueError(f"dilations must be positive integers, got {dilations}")
    weights = channel_softmax(logits)
    # The anchor's blend folded into the step, h <- (1 - a)(w0 initial + sum_k wk nk) + a anchor as
    # base + sum_k w'k nk: two full-plane passes fewer per step.
    base, neighbour_weights = weights[:, :1] * initial, weights[:, 1:]
    if anchor is not None:
        released = 1 - anchor_weight
        base = released * base + anchor_weight * anchor
        neighbour_weights = released * neighbour_weights
    if iterations and not tracing() and initial.shape == base.shape and set(dilations) == {1}:
        kernels = numba_module("propagation_numba")
        if kernels and kernels.supports(initial, base, neighbour_weights):
            return kernels.propagate(initial, base, neighbour_weights, iterations)
    H, W = initial.shape[-2:]
    planes = neighbour_weights.split(1, dim=1)  # sliced once, not once per step
    h = initial
    for step in range(iterations):
        # The neighbour order of neighbours_3x3, as shifted views of one copy padded with the border
        # pixel (so a convex combination of positive depths stays positive there): 8 slices, not an unfold.
        d = int(dilations[step % len(dilations)])
        padded = F.pad(h, (d, d, d, d), mode="replicate")
        h = base
        for wk, (dy, dx) in zip(planes, _SHIFTS):
            h = h + wk * padded[..., d * dy:d * dy + H, d * dx:d * dx + W]
    return h


def image_gradient(d: Tensor) -> tuple[Tensor, Tensor]:
    """Forward differences of B×1×H×W ``d``; the last column of g_x and last row of g_y are 0."""
    gx = F.pad(d[..., :, 1:] - d[..., :, :-1], (0, 1))
    gy = F.pad(d[..., 1:, :] - d[..., :-1, :], (0, 0, 0, 1))
    return gx, gy


def gradient_adjoint(gx: Tensor, gy: Tensor) -> Tensor:
    """∇ᵀ of :func:`image_gradient` (its exact adjoint): the negative divergence of (g_x, g_y)."""
    gx = gx[..., :, :-1]
    gy = gy[..., :-1, :]
    return F.pad(gx, (1, 0)) - F.pad(gx, (0, 1)) + F.pad(gy, (0, 0, 1, 0)) - F.pad(gy, (0, 0, 0, 1))


def integrate_gradients(gx: Tensor, gy: Tensor, anchor: Tensor, weight: Tensor, initial: Tensor,
                        steps: int) -> Tensor:
    """Depth from a field of depth gradients (OGNI-DC's depth integration): ``steps`` conjugate-gradient
    steps, from ``initial``, on

        min_D  Σ (∂_x D − g_x)² + (∂_y D − g_y)²  +  Σ weight · (D − anchor)²

    (forward differences, :func:`image_gradient`; normal equations ``(∇ᵀ∇ + diag(weight)) D = ∇ᵀG +
    weight · anchor``). All B×1×H×W, ``weight`` >= 0 (0: no pull towards the anchor there). Unrolled,
    so autograd differentiates it, and it traces to ONNX. Where ``weight`` is 0 in a whole image only
    the gradients are fitted, and the constant offset stays that of ``initial``.
    """
    def apply_a(d: Tensor) -> Tensor:
        return gradient_adjoint(*image_gradient(d)) + weight * d

    def dot(a: Tensor, b: Tensor) -> Tensor:
        return (a * b).sum((1, 2, 3), keepdim=True)

    d = initial
    r = gradient_adjoint(gx, gy) + weight * anchor - apply_a(d)
    p, rr = r, dot(r, r)
    for _ in range(steps):
        ap = apply_a(p)
        # A zero residual (converged) gives 0/0: keep the step at 0 there.
        alpha = rr / dot(p, ap).clamp_min(1e-20)
        d = d + alpha * p
        r = r - alpha * ap
        rr_new = dot(r, r)
        p = r + (rr_new / rr.clamp_min(1e-20)) * p
        rr = rr_new
    return d
