"""The optional numba fast path of ``deform_conv2d`` (``backend="numba"``): fused CPU kernels.

Why: the pure-PyTorch tiled path (``deform_conv_tiled.py``) spends most of its time in separate
memory passes (index arithmetic, gather, weighting, and above all PyTorch's row scatter in the
backward). Here each of those is one numba loop over the samples of a tile of output pixels:
- forward: a parallel kernel writes the tile's bilinear × mask im2col columns, a (tile, K·C)
  matrix sized for L2, and one matmul with the (K·C, C_out) weights writes the tile's output;
- backward: ``grad_cols = grad_out_tile @ W`` (matmul), then ONE kernel per tile that reads the 4
  corners of every sample once and from them scatters the input gradient, forms the offset and
  mask gradients (dot products of ``grad_cols`` with the corner differences) and recomputes the
  tile's columns for ``grad_weight = grad_out_tileᵀ @ cols``.
The input gradient is scattered into one private buffer per chunk of the tile (one chunk per
thread), summed at the end of each image: no atomics, deterministic for a given thread count.

Bilinear rule, as torchvision's: corners outside the image contribute 0, to the value and to
every gradient. So a sample has no effect unless -1 <= y < H and -1 <= x < W (exactly on
y = -1 its value is 0 but, as in torchvision, its position gradient is not). The input is copied
channels-last and zero-bordered by 1 pixel, so the 4 corners of any such sample are valid,
contiguous C-vectors and the inner loops need no bounds tests. Positions are formed in the input
dtype (base + offset), as torchvision does, so samples on exact integer positions take the same
corners (and one-sided position gradient) as its kernel.

Applies to CPU float32/float64 with conv groups == 1 (:func:`supports`); ``deform_conv2d`` falls
back to the pure-PyTorch paths elsewhere. The kernels are compiled on first use per dtype and
cached on disk (``cache=True``), so later processes start at once.
"""

from __future__ import annotations

import numba
import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor
from torch.autograd.function import once_differentiable

# Bytes of im2col columns per tile: the tile's columns, its grad_cols and a core's share of the
# input stay in L2 (2 MiB per core on the reference machine) while the matmul reads them.
TILE_BYTES = 1 << 20


def supports(x: Tensor, groups: int) -> bool:
    """Whether the numba kernels serve this call (else ``deform_conv2d`` uses the torch paths)."""
    return x.device.type == "cpu" and groups == 1 and x.dtype in (torch.float32, torch.float64)


def _threads() -> int:
    """Follow torch's thread count (capped by numba's pool size)."""
    n = max(1, min(torch.get_num_threads(), numba.config.NUMBA_NUM_THREADS))
    numba.set_num_threads(n)
    return n


@numba.njit(cache=True, nogil=True, parallel=True)
def _columns_kernel(table, offset, mask, has_mask, base_y, base_x, lo, hi, wo, h, w, one, cols):
    """cols[i, k·C + g·Cg + c] = mask · bilinear(table, y, x)[g·Cg + c] for output pixel lo + i.

    table (Hp, Wp, C) zero-bordered channels-last input; offset (2·G·K, L); mask (G·K, L);
    base_y (K, Ho), base_x (K, Wo) undeformed positions in the input dtype.
    """
    n_taps = base_y.shape[0]
    c_all = table.shape[2]
    n_groups = offset.shape[0] // (2 * n_taps)
    cg = c_all // n_groups
    zero = one - one
    for i in numba.prange(hi - lo):
        pix = lo + i
        oy = pix // wo
        ox = pix - oy * wo
        for k in range(n_taps):
            for g in range(n_groups):
                ch = g * n_taps + k
                col0 = k * c_all + g * cg
                y = base_y[k, oy] + offset[2 * ch, pix]
                x = base_x[k, ox] + offset[2 * ch + 1, pix]
                if not (y >= -1 and y < h and x >= -1 and x < w):
                    for c in range(cg):
                        cols[i, col0 + c] = zero
                    continue
                m = mask[ch, pix] if has_mask else one
                y0 = np.floor(y)
                x0 = np.floor(x)
                fy = y - y0
                fx = x - x0
                hy = one - fy
                hx = one - fx
                w00 = hy * hx * m
                w01 = hy * fx * m
                w10 = fy * hx * m
                w11 = fy * fx * m
                iy = int(y0) + 1  # +1: the zero border
                ix = int(x0) + 1
                r0 = table[iy, ix, g * cg:(g + 1) * cg]
                r1 = table[iy, ix + 1, g * cg:(g + 1) * cg]
                r2 = table[iy + 1, ix, g * cg:(g + 1) * cg]
                r3 = table[iy + 1, ix + 1, g * cg:(g + 1) * cg]
                out = cols[i, col0:col0 + cg]
                for c in range(cg):
                    out[c] = w00 * r0[c] + w01 * r1[c] + w10 * r2[c] + w11 * r3[c]


@numba.njit(cache=True, nogil=True, parallel=True, fastmath={"reassoc", "contract"})
def _backward_kernel(table, offset, mask, has_mask, base_y, base_x, lo, hi, wo, h, w, one,
                     grad_cols, cols, need_cols, grad_tables, need_x, grad_offset, need_offset,
                     grad_mask, need_mask):
    """One pass over a tile's samples: input gradient (into ``grad_tables[chunk]``), offset and
    mask gradients (into ``grad_offset``/``grad_mask`` (.., L)) and the tile's columns."""
    n_taps = base_y.shape[0]
    c_all = table.shape[2]
    n_groups = offset.shape[0] // (2 * n_taps)
    cg = c_all // n_groups
    zero = one - one
    n_chunks = grad_tables.shape[0]
    count = hi - lo
    need_dots = need_offset or need_mask
    for chunk in numba.prange(n_chunks):
        gt = grad_tables[chunk]
        for i in range(chunk * count // n_chunks, (chunk + 1) * count // n_chunks):
            pix = lo + i
            oy = pix // wo
            ox = pix - oy * wo
            for k in range(n_taps):
                for g in range(n_groups):
                    ch = g * n_taps + k
                    col0 = k * c_all + g * cg
                    y = base_y[k, oy] + offset[2 * ch, pix]
                    x = base_x[k, ox] + offset[2 * ch + 1, pix]
                    if not (y >= -1 and y < h and x >= -1 and x < w):
                        # All 4 corners outside the image: zero value and gradients; outputs start at zero.
                        if need_cols:
                            for c in range(cg):
                                cols[i, col0 + c] = zero
                        continue
                    m = mask[ch, pix] if has_mask else one
                    y0 = np.floor(y)
                    x0 = np.floor(x)
                    fy = y - y0
                    fx = x - x0
                    hy = one - fy
                    hx = one - fx
                    iy = int(y0) + 1
                    ix = int(x0) + 1
                    gc = grad_cols[i, col0:col0 + cg]
                    if need_dots or need_cols:
                        r0 = table[iy, ix, g * cg:(g + 1) * cg]
                        r1 = table[iy, ix + 1, g * cg:(g + 1) * cg]
                        r2 = table[iy + 1, ix, g * cg:(g + 1) * cg]
                        r3 = table[iy + 1, ix + 1, g * cg:(g + 1) * cg]
                        w00 = hy * hx
                        w01 = hy * fx
                        w10 = fy * hx
                        w11 = fy * fx
                        if need_dots:
                            s_val = zero
                            s_y = zero
                            s_x = zero
                            for c in range(cg):
                                a, b, d, e = r0[c], r1[c], r2[c], r3[c]
                                s_val += gc[c] * (w00 * a + w01 * b + w10 * d + w11 * e)
                                s_y += gc[c] * (hx * (d - a) + fx * (e - b))
                                s_x += gc[c] * (hy * (b - a) + fy * (e - d))
                            if need_offset:
                                grad_offset[2 * ch, pix] = m * s_y
                                grad_offset[2 * ch + 1, pix] = m * s_x
                            if need_mask:
                                grad_mask[ch, pix] = s_val
                        if need_cols:
                            out = cols[i, col0:col0 + cg]
                            w00m, w01m, w10m, w11m = w00 * m, w01 * m, w10 * m, w11 * m
                            for c in range(cg):
                                out[c] = w00m * r0[c] + w01m * r1[c] + w10m * r2[c] + w11m * r3[c]
                    if need_x:
                        # One loop per corner: each is a plain a += s·b that vectorises.
                        for dy in range(2):
                            wy = (hy if dy == 0 else fy) * m
                            for dx in range(2):
                                wgt = wy * (hx if dx == 0 else fx)
                                dst = gt[iy + dy, ix + dx, g * cg:(g + 1) * cg]
                                for c in range(cg):
                                    dst[c] += wgt * gc[c]


class _Plan:
    """Shapes, numpy views and undeformed positions shared by forward and backward."""

    def __init__(self, x: Tensor, offset: Tensor, mask: Tensor | None, weight: Tensor, stride, padding, dilation):
        self.n, self.c, self.h, self.w = x.shape
        self.c_out, _, kh, self.kw = weight.shape
        self.k = kh * self.kw
        self.ho, self.wo = offset.shape[2:]
        self.l = self.ho * self.wo
        self.dtype = x.dtype
        self.one = np.float32(1) if x.dtype == torch.float32 else np.float64(1)
        self.tile = max(1, TILE_BYTES // (x.element_size() * self.k * self.c))
        ky = torch.arange(kh, dtype=x.dtype).repeat_interleave(self.kw) * dilation[0]
        kx = torch.arange(self.kw, dtype=x.dtype).repeat(kh) * dilation[1]
        oy = torch.arange(self.ho, dtype=x.dtype) * stride[0] - padding[0]
        ox = torch.arange(self.wo, dtype=x.dtype) * stride[1] - padding[1]
        self.base_y = (ky[:, None] + oy[None]).numpy()
        self.base_x = (kx[:, None] + ox[None]).numpy()
        self.offset = offset.detach().contiguous().view(self.n, -1, self.l).numpy()
        self.has_mask = mask is not None
        self.mask = (mask.detach().contiguous().view(self.n, -1, self.l).numpy() if self.has_mask
                     else np.zeros((self.n, 1, 1), self.base_y.dtype))
        self.weight_kc = weight.detach().permute(0, 2, 3, 1).reshape(self.c_out, self.k * self.c)

    def table(self, x: Tensor) -> np.ndarray:
        """Channels-last, 1-pixel zero-bordered input: (N, H+2, W+2, C)."""
        return F.pad(x.detach(), (1, 1, 1, 1)).permute(0, 2, 3, 1).contiguous().numpy()

    def tiles(self):
        for lo in range(0, self.l, self.tile):
            yield lo, min(self.l, lo + self.tile)

    def geometry(self, b: int) -> tuple:
        """The kernels' leading arguments for image ``b`` (after the table)."""
        return (self.offset[b], self.mask[b], self.has_mask, self.base_y, self.base_x)


class NumbaDeformConv2d(torch.autograd.Function):
    """``deform_conv2d`` without bias, groups == 1; arguments as ``TiledDeformConv2d``."""

    @staticmethod
    def forward(ctx, x, offset, mask, weight, stride, padding, dilation):
        _threads()
        plan = _Plan(x, offset, mask, weight, stride, padding, dilation)
        table = plan.table(x)
        out = x.new_empty(plan.n, plan.l, plan.c_out)
        cols = x.new_empty(plan.tile, plan.k * plan.c)
        cols_np = cols.numpy()
        weight_t = plan.weight_kc.t()
        for b in range(plan.n):
            for lo, hi in plan.tiles():
                _columns_kernel(table[b], *plan.geometry(b), lo, hi, plan.wo, plan.h, plan.w,
                                plan.one, cols_np)
                torch.mm(cols[:hi - lo], weight_t, out=out[b, lo:hi])
        ctx.save_for_backward(x, offset, mask, weight)
        ctx.conv_args = (stride, padding, dilation)
        return out.view(plan.n, plan.ho, plan.wo, plan.c_out).permute(0, 3, 1, 2).contiguous()

    @staticmethod
    @once_differentiable
    def backward(ctx, grad_out):
        x, offset, mask, weight = ctx.saved_tensors
        n_chunks = _threads()
        plan = _Plan(x, offset, mask, weight, *ctx.conv_args)
        need_x, need_offset, need_mask, need_weight = ctx.needs_input_grad[:4]
        need_mask = need_mask and mask is not None
        table = plan.table(x)
        grad_rows = grad_out.permute(0, 2, 3, 1).reshape(plan.n, plan.l, plan.c_out)
        kc = plan.k * plan.c
        grad_cols = x.new_empty(plan.tile, kc)
        cols = x.new_empty(plan.tile if need_weight else 1, kc)
        grad_tables = x.new_zeros((n_chunks, *table.shape[1:]) if need_x else (1, 1, 1, 1))
        grad_x = x.new_empty(x.shape) if need_x else None
        grad_offset = x.new_zeros(plan.offset.shape) if need_offset else x.new_zeros(1, 1, 1)
        grad_mask = x.new_zeros(plan.mask.shape) if need_mask else x.new_zeros(1, 1, 1)
        grad_weight_kc = torch.zeros_like(plan.weight_kc) if need_weight else None
        grad_cols_np, cols_np, grad_tables_np = grad_cols.numpy(), cols.numpy(), grad_tables.numpy()
        for b in range(plan.n):
            if need_x and b:
                grad_tables.zero_()
            g_off = grad_offset[b].numpy() if need_offset else grad_offset[0].numpy()
            g_mask = grad_mask[b].numpy() if need_mask else grad_mask[0].numpy()
            for lo, hi in plan.tiles():
                g_out = grad_rows[b, lo:hi]
                torch.mm(g_out, plan.weight_kc, out=grad_cols[:hi - lo])
                _backward_kernel(table[b], *plan.geometry(b), lo, hi, plan.wo, plan.h, plan.w,
                                 plan.one, grad_cols_np, cols_np, need_weight, grad_tables_np, need_x,
                                 g_off, need_offset, g_mask, need_mask)
                if need_weight:
                    grad_weight_kc.addmm_(g_out.t(), cols[:hi - lo])
            if need_x:
                summed = grad_tables.sum(0) if n_chunks > 1 else grad_tables[0]
                grad_x[b] = summed[1:plan.h + 1, 1:plan.w + 1].permute(2, 0, 1)
        grad_weight = None
        if need_weight:
            grad_weight = grad_weight_kc.view(plan.c_out, *weight.shape[2:], plan.c).permute(0, 3, 1, 2)
        return (grad_x, grad_offset.view(offset.shape) if need_offset else None,
                grad_mask.view(mask.shape) if need_mask else None, grad_weight, None, None, None)
