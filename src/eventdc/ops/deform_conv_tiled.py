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
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

# Bytes of im2col columns per tile: small enough for L2, large enough to amortise per-tile overhead.
TILE_BYTES = 1 << 21


class _Plan:
    """Shapes and constant index tensors shared by the forward and the backward pass."""

    def __init__(self, x: Tensor, offset: Tensor, weight: Tensor, stride, padding, dilation):
        self.n, self.c, self.h, self.w = x.shape
        self.c_out, _, kh, kw = weight.shape
        self.k = kh * kw
        self.ho, self.wo = offset.shape[2:]
        self.l = self.ho * self.wo
        self.g = offset.shape[1] // (2 * self.k)
        self.cg = self.c // self.g
        self.hp, self.wp = self.h + 3, self.w + 3
        dev, dt = x.device, x.dtype
        oy = torch.arange(self.ho, device=dev) * stride[0] - padding[0]
        ox = torch.arange(self.wo, device=dev) * stride[1] - padding[1]
        ky = torch.arange(kh, device=dev).repeat_interleave(kw) * dilation[0]
        kx = torch.arange(kw, device=dev).repeat(kh) * dilation[1]
        # Undeformed positions (L, K, 1, 2) as (y, x).
        by = (oy[:, None, None] + ky[None, None, :]).expand(self.ho, self.wo, self.k)
        bx = (ox[None, :, None] + kx[None, None, :]).expand(self.ho, self.wo, self.k)
        self.base = torch.stack((by, bx), -1).reshape(self.l, self.k, 1, 2).to(dt)
        self.low = torch.tensor([-1.0, -1.0], device=dev, dtype=dt)
        self.high = torch.tensor([float(self.h), float(self.w)], device=dev, dtype=dt)
        self.corner_step = torch.tensor([0, 1, self.wp, self.wp + 1], device=dev)
        self.group_step = (torch.arange(self.g, device=dev) * (self.hp * self.wp)).view(1, 1, self.g)
        self.tile = max(1, TILE_BYTES // (4 * self.k * self.c))

    def table(self, x: Tensor) -> Tensor:
        """Channels-last, zero-padded input rows: (N, G·Hp·Wp, C/G)."""
        xp = F.pad(x, (1, 2, 1, 2))
        rows = xp.view(self.n, self.g, self.cg, self.hp * self.wp).transpose(2, 3).contiguous()
        return rows.view(self.n, self.g * self.hp * self.wp, self.cg)

    def sampling(self, offset_tile: Tensor, mask_tile: Tensor | None, lo: int, hi: int):
        """Corner indices (R, 4) and top-left corners (R,), bilinear weights (Lt, K, G, 4), fractions.

        ``offset_tile`` is (Lt, K, G, 2), ``mask_tile`` (Lt, K, G); rows R = Lt·K·G in that order.
        """
        pos = self.base[lo:hi] + offset_tile
        clamped = torch.clamp(pos, self.low, self.high)
        corner0 = torch.floor(clamped)
        frac = clamped - corner0
        corner0 = corner0.long() + 1  # +1: the zero padding on top/left
        top_left = (corner0[..., 0] * self.wp + corner0[..., 1] + self.group_step).view(-1)
        index = (top_left.unsqueeze(-1) + self.corner_step)
        fy, fx = frac[..., 0:1], frac[..., 1:2]
        wy = torch.cat((1 - fy, fy), -1)
        wx = torch.cat((1 - fx, fx), -1)
        bilinear = (wy.unsqueeze(-1) * wx.unsqueeze(-2)).flatten(-2)  # (Lt, K, G, 4): y0x0 y0x1 y1x0 y1x1
        weights = bilinear if mask_tile is None else bilinear * mask_tile.unsqueeze(-1)
        inside = (pos > self.low) & (pos < self.high)
        return index, top_left, weights, bilinear, frac, inside

    def tiles(self):
        for lo in range(0, self.l, self.tile):
            yield lo, min(self.l, lo + self.tile)


def _offset_rows(offset: Tensor, plan: _Plan) -> Tensor:
    # (N, G·K·2, Ho, Wo) -> (N, L, K, G, 2), the row order of the column buffer; contiguous so that
    # the per-tile index arithmetic runs on dense memory.
    return offset.view(plan.n, plan.g, plan.k, 2, plan.l).permute(0, 4, 2, 1, 3).contiguous()


def _mask_rows(mask: Tensor | None, plan: _Plan) -> Tensor | None:
    return None if mask is None else mask.view(plan.n, plan.g, plan.k, plan.l).permute(0, 3, 2, 1).contiguous()


class TiledDeformConv2d(torch.autograd.Function):
    @staticmethod
    def forward(ctx, x, offset, mask, weight, stride, padding, dilation):
        plan = _Plan(x, offset, weight, stride, padding, dilation)
        table = plan.table(x)
        offsets, masks = _offset_rows(offset, plan), _mask_rows(mask, plan)
        weight_kc = weight.permute(0, 2, 3, 1).reshape(plan.c_out, plan.k * plan.c)
        out = x.new_empty(plan.n, plan.l, plan.c_out)
        for b in range(plan.n):
            for lo, hi in plan.tiles():
                index, _, weights, *_ = plan.sampling(offsets[b, lo:hi], None if masks is None else masks[b, lo:hi],
                                                   lo, hi)
                cols = F.embedding_bag(index, table[b], mode="sum", per_sample_weights=weights.reshape(-1, 4))
                torch.matmul(cols.view(hi - lo, -1), weight_kc.t(), out=out[b, lo:hi])
        ctx.save_for_backward(x, offset, mask, weight)
        ctx.conv_args = (stride, padding, dilation)
        return out.view(plan.n, plan.ho, plan.wo, plan.c_out).permute(0, 3, 1, 2).contiguous()

    @staticmethod
    def backward(ctx, grad_out):
        x, offset, mask, weight = ctx.saved_tensors
        plan = _Plan(x, offset, weight, *ctx.conv_args)
        need_x, need_offset, need_mask, need_weight = ctx.needs_input_grad[:4]
        need_mask = need_mask and mask is not None
        table = plan.table(x)
        # Row p of ``quad`` holds the 4 corners whose top-left is p, so one gather (or one scatter)
        # of 4·C-long rows serves a whole bilinear sample; PyTorch's row scatter is far slower than
        # its gather, and 4x longer rows cut its cost per value.
        quad = _quad_rows(table, plan) if (need_offset or need_mask) else None
        offsets, masks = _offset_rows(offset, plan), _mask_rows(mask, plan)
        weight_kc = weight.permute(0, 2, 3, 1).reshape(plan.c_out, plan.k * plan.c)
        grad_rows = grad_out.permute(0, 2, 3, 1).reshape(plan.n, plan.l, plan.c_out)
        grad_quad = x.new_zeros(plan.n, table.shape[1], 4 * plan.cg) if need_x else None
        grad_weight_kc = torch.zeros_like(weight_kc) if need_weight else None
        grad_pos = x.new_zeros(plan.n, plan.l, plan.k, plan.g, 2) if need_offset else None
        grad_mask = x.new_zeros(plan.n, plan.l, plan.k, plan.g) if need_mask else None
        for b in range(plan.n):
            for lo, hi in plan.tiles():
                mask_tile = None if masks is None else masks[b, lo:hi]
                index, top_left, weights, bilinear, frac, inside = plan.sampling(offsets[b, lo:hi], mask_tile,
                                                                                 lo, hi)
                g_out = grad_rows[b, lo:hi]
                if need_weight:
                    cols = F.embedding_bag(index, table[b], mode="sum", per_sample_weights=weights.reshape(-1, 4))
                    grad_weight_kc.addmm_(g_out.t(), cols.view(hi - lo, -1))
                grad_cols = (g_out @ weight_kc).view(-1, 1, plan.cg)  # (R, 1, C/G)
                if need_x:
                    grad_quad[b].index_add_(0, top_left, (grad_cols * weights.reshape(-1, 4, 1)).view(-1, 4 * plan.cg))
                if need_offset or need_mask:
                    corners = quad[b].index_select(0, top_left).view(-1, 4, plan.cg)
                    dw = (corners * grad_cols).sum(-1).view(weights.shape)  # d loss / d corner weight
                    if need_mask:
                        grad_mask[b, lo:hi] = (dw * bilinear).sum(-1)
                    if need_offset:
                        if mask_tile is not None:
                            dw = dw * mask_tile.unsqueeze(-1)
                        fy, fx = frac[..., 0], frac[..., 1]
                        d00, d01, d10, d11 = dw.unbind(-1)
                        gy = (d10 - d00) * (1 - fx) + (d11 - d01) * fx
                        gx = (d01 - d00) * (1 - fy) + (d11 - d10) * fy
                        grad_pos[b, lo:hi] = torch.stack((gy, gx), -1) * inside
        grad_x = grad_offset = grad_weight = None
        if need_x:
            grad_table = _unquad_rows(grad_quad, plan)
            grad_x = grad_table.view(plan.n, plan.g, plan.hp * plan.wp, plan.cg).transpose(2, 3).reshape(
                plan.n, plan.c, plan.hp, plan.wp)[:, :, 1:plan.h + 1, 1:plan.w + 1]
        if need_offset:
            grad_offset = grad_pos.permute(0, 3, 2, 4, 1).reshape(offset.shape)
        if need_mask:
            grad_mask = grad_mask.permute(0, 3, 2, 1).reshape(mask.shape)
        if need_weight:
            grad_weight = grad_weight_kc.view(plan.c_out, *weight.shape[2:], plan.c).permute(0, 3, 1, 2)
        return grad_x, grad_offset, grad_mask, grad_weight, None, None, None


def _quad_rows(table: Tensor, plan: _Plan) -> Tensor:
    """(N, P, C/G) -> (N, P, 4·C/G): row p = rows p, p+1, p+Wp, p+Wp+1 (zeros past the end)."""
    padded = F.pad(table, (0, 0, 0, plan.wp + 1))
    rows = table.shape[1]
    return torch.cat([padded[:, s:s + rows] for s in plan.corner_step.tolist()], -1)


def _unquad_rows(grad_quad: Tensor, plan: _Plan) -> Tensor:
    """Adjoint of ``_quad_rows``: add each corner's gradient back at its own row."""
    rows, cg = grad_quad.shape[1], plan.cg
    out = F.pad(grad_quad[..., :cg], (0, 0, 0, plan.wp + 1))
    for j, s in enumerate(plan.corner_step.tolist()[1:], start=1):
        out[:, s:s + rows] += grad_quad[..., j * cg:(j + 1) * cg]
    return out[:, :rows]
