"""The CPU fast path of ``deform_conv2d``: tiled im2col through ``embedding_bag``, hand-written backward.

Why: a deformable conv is im2col (K bilinear samples per output pixel and channel) plus one matmul.
Done in one piece, the K×C×Ho×Wo column buffer is far larger than the caches and every pass over it
runs at memory speed. Here the output pixels are processed in tiles whose columns fit in L2, and
each tile's 4-corner gather and weighted sum is a single ``embedding_bag(mode="sum")`` call: the
rows of a channels-last copy of the input are the "embeddings", the 4 corners of a sample are a
"bag" and the bilinear weights × mask are the per-sample weights.

The input is zero-padded by 1 pixel on top/left and 2 on bottom/right and positions are clamped to
[-1, H] × [-1, W], so every corner index is valid and a position outside the image reads zeros:
exactly torchvision's rule (a sample is 0 when y <= -1, y >= H, x <= -1 or x >= W).

Per-sample quantities are kept as separate contiguous 1-D planes (y, x, weights per corner): on
CPU, elementwise ops over dense 1-D memory vectorise, while ops over small trailing dimensions
(2 or 4 wide) do not.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

# Bytes of im2col columns per tile: small enough for L2, large enough to amortise per-tile overhead.
TILE_BYTES = 1 << 21


# Below this many channels per offset group the per-sample index arithmetic outweighs the gather,
# and one grid_sample over all taps is faster (measured at 320x256: 1 channel 15 vs 105 ms, 16: 126 vs 69).
MIN_CHANNELS = 16


def supports(x: Tensor, offset_groups: int) -> bool:
    """Whether the tiled path applies (and is the faster one) for this input."""
    rows = offset_groups * (x.shape[2] + 3) * (x.shape[3] + 3)  # row indices are formed in float: exact < 2**24
    return (x.dtype in (torch.float32, torch.float64) and rows < 1 << 24
            and x.shape[1] // offset_groups >= MIN_CHANNELS)


def tap_major_weight(weight: Tensor) -> Tensor:
    """The (C_out, C, kh, kw) ``weight`` as the (C_out, K·C) matrix, (tap, channel) order, that multiplies
    im2col columns whose rows are taps × channels."""
    c_out, c, kh, kw = weight.shape
    return weight.permute(0, 2, 3, 1).reshape(c_out, kh * kw * c)


def columns_times_weight(cols: Tensor, weight_kc: Tensor, bias: Tensor | None, out: Tensor) -> None:
    """out (C_out, t) = weight_kc (C_out, K·C) @ cols (t, K·C)ᵀ + bias (:func:`tap_major_weight`), through
    :func:`matmul`; the copy puts the (t, C_out) result into the output's rows (a transpose when the
    output is NCHW).

    Why oneDNN's matmul: MKL's sgemm (``torch.mm``) ran this product at 60-113 GFLOP/s where the 3x3
    conv it stands in for ran at 130-340, and oneDNN's convolution of the columns as a (1, C, 1, t·K)
    image (the form before 2026-12-25) took 0.96-1.16x the matmul's time, side by side in
    benchmarks/deform_conv.py's third table (2-core AMD EPYC; BENCHMARKS.md)."""
    result = matmul(cols, weight_kc.t())
    if bias is None:
        out.copy_(result.t())
    else:
        torch.add(result.t(), bias[:, None], out=out)


def _onednn_linear():
    """torch's own ``mkldnn::_linear_pointwise`` (oneDNN's matmul; the kernel torch.compile's CPU backend
    calls for a linear layer), or None where this torch build lacks it."""
    try:
        return torch.ops.mkldnn._linear_pointwise.default
    except (AttributeError, RuntimeError):
        return None


_LINEAR = _onednn_linear()


def matmul(a: Tensor, b: Tensor) -> Tensor:
    """``a @ b`` (2-D), through oneDNN's matmul for CPU float32 where torch has it, else ``torch.mm``.

    Why: ``torch.mm`` is MKL's sgemm, which on the AMD VM ran the deform conv backward's two products
    per tile at 75-94 GFLOP/s on one thread, against oneDNN's 79-185, 1.1-2.0x slower
    (benchmarks/deform_conv.py's fourth table; BENCHMARKS.md, "The backward's products through oneDNN's
    matmul"). Sums in another order: equal to ``torch.mm`` to float rounding."""
    if _LINEAR is not None and a.dtype == torch.float32 and a.device.type == "cpu" and b.dtype == torch.float32:
        return _LINEAR(a, b.t(), None, "none", [], "")
    return torch.mm(a, b)


class Shapes:
    """The sizes of one deformable conv: input N, C, H, W; C_out and K taps (kh, kw); output Ho, Wo
    and L = Ho·Wo pixels; G offset groups."""

    def __init__(self, x: Tensor, offset: Tensor, weight: Tensor):
        self.n, self.c, self.h, self.w = x.shape
        self.c_out, _, self.kh, self.kw = weight.shape
        self.k = self.kh * self.kw
        self.ho, self.wo = offset.shape[2:]
        self.l = self.ho * self.wo
        self.g = offset.shape[1] // (2 * self.k)


class _Plan(Shapes):
    """Shapes, padded input rows and per-sample position planes shared by forward and backward.

    A "sample" is one (output pixel l, tap k, offset group g); samples are ordered (l, k, g), which
    makes a tile's columns the contiguous (Lt, K·C) matrix the weights multiply.
    """

    def __init__(self, x: Tensor, offset: Tensor, mask: Tensor | None, weight: Tensor, stride, padding, dilation):
        super().__init__(x, offset, weight)
        kh, kw = self.kh, self.kw
        self.cg = self.c // self.g
        self.hp, self.wp = self.h + 3, self.w + 3
        self.samples_per_pixel = self.k * self.g
        self.tile = max(1, TILE_BYTES // (4 * self.k * self.c))
        dev, dt = x.device, x.dtype
        oy = torch.arange(self.ho, device=dev, dtype=dt) * stride[0] - padding[0]
        ox = torch.arange(self.wo, device=dev, dtype=dt) * stride[1] - padding[1]
        ky = torch.arange(kh, device=dev, dtype=dt).repeat_interleave(kw) * dilation[0]
        kx = torch.arange(kw, device=dev, dtype=dt).repeat(kh) * dilation[1]
        shape = (self.ho, self.wo, self.k, self.g)
        base_y = (oy.view(-1, 1, 1, 1) + ky.view(1, 1, -1, 1)).expand(shape).reshape(-1)
        base_x = (ox.view(1, -1, 1, 1) + kx.view(1, 1, -1, 1)).expand(shape).reshape(-1)
        # Offsets (N, G·K·2, Ho, Wo) -> planes (N, L·K·G) in sample order.
        off = offset.view(self.n, self.g, self.k, 2, self.l).permute(3, 0, 4, 2, 1)
        self.y = (off[0].reshape(self.n, -1) + base_y)
        self.x = (off[1].reshape(self.n, -1) + base_x)
        self.mask = (None if mask is None else
                     mask.view(self.n, self.g, self.k, self.l).permute(0, 3, 2, 1).reshape(self.n, -1))
        self.group_base = (torch.arange(self.g, device=dev, dtype=dt) * (self.hp * self.wp)).repeat(self.l * self.k)

    def table(self, x: Tensor) -> Tensor:
        """Channels-last, zero-padded input rows: (N, G·Hp·Wp, C/G)."""
        xp = F.pad(x, (1, 2, 1, 2))
        rows = xp.view(self.n, self.g, self.cg, self.hp * self.wp).transpose(2, 3).contiguous()
        return rows.view(self.n, self.g * self.hp * self.wp, self.cg)

    def tiles(self):
        step = self.samples_per_pixel
        for lo in range(0, self.l, self.tile):
            hi = min(self.l, lo + self.tile)
            yield lo, hi, slice(lo * step, hi * step)

    def sampling(self, b: int, rows: slice):
        """One tile: corner rows (R, 4), top-left rows (R,), weights (R, 4) and the bilinear parts."""
        y = self.y[b, rows].clamp(-1, self.h)
        x = self.x[b, rows].clamp(-1, self.w)
        y0, x0 = torch.floor(y), torch.floor(x)
        fy, fx = y - y0, x - x0
        # +1 row and column: the zero padding on top/left.
        top_left = ((y0 + 1) * self.wp + (x0 + 1) + self.group_base[rows]).long()
        index = torch.stack((top_left, top_left + 1, top_left + self.wp, top_left + self.wp + 1), 1)
        hy, hx = 1 - fy, 1 - fx
        my, mhy = (fy, hy) if self.mask is None else (fy * self.mask[b, rows], hy * self.mask[b, rows])
        weights = torch.stack((mhy * hx, mhy * fx, my * hx, my * fx), 1)
        return index, top_left, weights, (fy, fx, hy, hx)

    def inside(self, b: int, rows: slice) -> tuple[Tensor, Tensor]:
        # Where the position gradient is not zero. torchvision keeps its one-sided derivative at
        # exactly -1 (every border tap at zero offsets, i.e. at initialisation) and drops it at H, W.
        y, x = self.y[b, rows], self.x[b, rows]
        return (y >= -1) & (y < self.h), (x >= -1) & (x < self.w)


class TiledDeformConv2d(torch.autograd.Function):
    @staticmethod
    def forward(ctx, x, offset, mask, weight, stride, padding, dilation):
        plan = _Plan(x, offset, mask, weight, stride, padding, dilation)
        table = plan.table(x)
        out = x.new_empty(plan.n, plan.c_out, plan.ho, plan.wo)
        out_rows = out.view(plan.n, plan.c_out, plan.l)
        weight_kc = tap_major_weight(weight)
        for b in range(plan.n):
            for lo, hi, rows in plan.tiles():
                index, _, weights, _ = plan.sampling(b, rows)
                cols = F.embedding_bag(index, table[b], mode="sum", per_sample_weights=weights)
                columns_times_weight(cols.view(hi - lo, -1), weight_kc, None, out_rows[b, :, lo:hi])
        ctx.save_for_backward(x, offset, mask, weight)
        ctx.conv_args = (stride, padding, dilation)
        return out

    @staticmethod
    def backward(ctx, grad_out):
        x, offset, mask, weight = ctx.saved_tensors
        plan = _Plan(x, offset, mask, weight, *ctx.conv_args)
        need_x, need_offset, need_mask, need_weight = ctx.needs_input_grad[:4]
        need_mask = need_mask and mask is not None
        need_dw = need_offset or need_mask
        table = plan.table(x)
        weight_kc = tap_major_weight(weight)
        grad_rows = grad_out.permute(0, 2, 3, 1).reshape(plan.n, plan.l, plan.c_out)
        # Row p of ``grad_quad`` collects the gradients of the 4 corners whose top-left is p, so one
        # scatter of 4·C-long rows serves a whole sample: PyTorch's row scatter costs per value
        # much more than its gather, and 4x longer rows cut that cost.
        grad_quad = x.new_zeros(plan.n, table.shape[1], 4, plan.cg) if need_x else None
        grad_weight_kc = torch.zeros_like(weight_kc) if need_weight else None
        grad_y = x.new_zeros(plan.n, plan.y.shape[1]) if need_offset else None
        grad_x_pos = torch.zeros_like(grad_y) if need_offset else None
        grad_mask = x.new_zeros(plan.n, plan.y.shape[1]) if need_mask else None
        for b in range(plan.n):
            for lo, hi, rows in plan.tiles():
                index, top_left, weights, (fy, fx, hy, hx) = plan.sampling(b, rows)
                g_out = grad_rows[b, lo:hi]
                if need_weight:
                    cols = F.embedding_bag(index, table[b], mode="sum", per_sample_weights=weights)
                    grad_weight_kc += matmul(g_out.t(), cols.view(hi - lo, -1))
                grad_cols = matmul(g_out, weight_kc).view(-1, plan.cg)  # (R, C/G)
                if need_x:
                    spread = torch.empty(grad_cols.shape[0], 4, plan.cg, dtype=x.dtype, device=x.device)
                    for j in range(4):
                        torch.mul(grad_cols, weights[:, j:j + 1], out=spread[:, j])
                    grad_quad[b].index_add_(0, top_left, spread)
                if need_dw:
                    # d(sample)/dy, d(sample)/dx and the unmasked sample are bilinear combinations of
                    # the same 4 corners: one embedding_bag gives all three, then a dot with grad_cols.
                    sets = []
                    if need_offset:
                        sets += [torch.stack((-hx, -fx, hx, fx), 1), torch.stack((-hy, hy, -fy, fy), 1)]
                    if need_mask:
                        sets.append(torch.stack((hy * hx, hy * fx, fy * hx, fy * fx), 1))
                    samples = F.embedding_bag(index.repeat(len(sets), 1), table[b], mode="sum",
                                              per_sample_weights=torch.cat(sets))
                    dots = (samples.view(len(sets), -1, plan.cg) * grad_cols).sum(-1)
                    if need_offset:
                        m = 1.0 if plan.mask is None else plan.mask[b, rows]
                        in_y, in_x = plan.inside(b, rows)
                        grad_y[b, rows] = m * dots[0] * in_y
                        grad_x_pos[b, rows] = m * dots[1] * in_x
                    if need_mask:
                        grad_mask[b, rows] = dots[-1]
        grad_x = grad_offset = grad_weight = None
        if need_x:
            grad_table = _unquad_rows(grad_quad.view(plan.n, -1, 4 * plan.cg), plan)
            grad_x = grad_table.view(plan.n, plan.g, plan.hp * plan.wp, plan.cg).transpose(2, 3).reshape(
                plan.n, plan.c, plan.hp, plan.wp)[:, :, 1:plan.h + 1, 1:plan.w + 1]
        if need_offset:
            # planes (N, L·K·G) -> (N, G, K, 2, L) -> offset layout
            both = torch.stack((grad_y, grad_x_pos), 0).view(2, plan.n, plan.l, plan.k, plan.g)
            grad_offset = both.permute(1, 4, 3, 0, 2).reshape(offset.shape)
        if need_mask:
            grad_mask = grad_mask.view(plan.n, plan.l, plan.k, plan.g).permute(0, 3, 2, 1).reshape(mask.shape)
        if need_weight:
            grad_weight = grad_weight_kc.view(plan.c_out, *weight.shape[2:], plan.c).permute(0, 3, 1, 2)
        return grad_x, grad_offset, grad_mask, grad_weight, None, None, None


def _corner_shifts(plan: _Plan) -> list[int]:
    return [0, 1, plan.wp, plan.wp + 1]


def _unquad_rows(grad_quad: Tensor, plan: _Plan) -> Tensor:
    """(N, P, 4·C/G) -> (N, P, C/G): add each corner's gradient (rows p, p+1, p+Wp, p+Wp+1) at its row."""
    rows, cg = grad_quad.shape[1], plan.cg
    out = F.pad(grad_quad[..., :cg], (0, 0, 0, plan.wp + 1))
    for j, s in enumerate(_corner_shifts(plan)[1:], start=1):
        out[:, s:s + rows] += grad_quad[..., j * cg:(j + 1) * cg]
    return out[:, :rows]
