"""The optional numba fast path of ``deform_conv2d`` (``backend="numba"``): fused CPU kernels.

Why: the pure-PyTorch tiled path (``deform_conv_tiled.py``) spends most of its time in separate
memory passes (index arithmetic, gather, weighting, and above all PyTorch's row scatter in the
backward). Here each of those is one numba loop over the samples of a tile of output pixels:
- forward: ``_tile_kernel`` writes the tile's bilinear × mask im2col columns, a (tile, K·C) matrix
  sized for L2, and one matmul with the (K·C, C_out) weights writes the tile's output rows;
- backward: ``grad_cols = grad_out_tile @ W`` (matmul), then ONE ``_tile_kernel`` pass per tile
  that reads the 4 corners of every sample once and from them scatters the input gradient, forms
  the offset and mask gradients (dot products of ``grad_cols`` with the corner differences) and
  recomputes the tile's columns for ``grad_weight += grad_out_tileᵀ @ cols``.
Parallelism: ``torch.get_num_threads()`` worker threads each take whole tiles (see ``_Workers``).
In the backward, tile t of an image goes to worker t mod T, which scatters into its own input- and
weight-gradient buffers, summed once per image: no atomics, and the result does not depend on
timing (only, at rounding level, on the thread count).

Bilinear rule, as torchvision's: corners outside the image contribute 0, to the value and to
every gradient. So a sample has no effect unless -1 <= y < H and -1 <= x < W (exactly on
y = -1 its value is 0 but, as in torchvision, its position gradient is not). The input is copied
channels-last and zero-bordered by 1 pixel, so the 4 corners of any such sample are valid,
contiguous C-vectors and the inner loops need no bounds tests. Positions are formed in the input
dtype (base + offset), as torchvision does, so samples on exact integer positions take the same
corners (and one-sided position gradient) as its kernel.

Applies to CPU float32/float64 with conv groups == 1 (:func:`supports`); ``deform_conv2d`` falls
back to the pure-PyTorch paths elsewhere. The kernels are compiled on first use per dtype and
cached on disk (``cache=True``), so later processes only load them (about a second).
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager

import numba
import numpy as np
import torch
from torch import Tensor
from torch.autograd.function import once_differentiable

from eventdc.ops.deform_conv import _base_grid
from eventdc.ops.deform_conv_tiled import Shapes

# Bytes of im2col columns per tile: the tile's columns, its grad_cols and a core's share of the
# input stay in L2 (2 MiB per core on the reference machine) while the matmul reads them.
TILE_BYTES = 1 << 20


def supports(x: Tensor, groups: int, *others: Tensor | None) -> bool:
    """Whether the numba kernels serve this call (else ``deform_conv2d`` uses the torch paths):
    CPU, conv groups == 1, float32 or float64, and ``others`` (offset, mask, weight) alike."""
    return (x.device.type == "cpu" and groups == 1 and x.dtype in (torch.float32, torch.float64)
            and all(t is None or (t.device == x.device and t.dtype == x.dtype) for t in others))


class _Workers:
    """A pool of ``torch.get_num_threads()`` Python threads, each running torch single-threaded.

    Why not ``prange`` + torch's own parallel matmul: numba's and torch's OpenMP runtimes are two
    separate thread pools, and each spins a few ms after every parallel region; alternating them
    per tile left both fighting for the cores. Here each worker takes whole tiles (numba kernel with
    the GIL released, then a single-threaded matmul on its own, L2-resident tile): no barriers and no
    spinning between tiles.
    """

    def __init__(self) -> None:
        self.pool: ThreadPoolExecutor | None = None
        self.size = 0
        self.threads = 1
        self.lock = threading.Lock()
        # A forked child (e.g. a DataLoader worker) inherits the pool object but not its threads.
        os.register_at_fork(after_in_child=self._forget)

    def _forget(self) -> None:
        self.pool, self.size, self.lock = None, 0, threading.Lock()

    def get(self, size: int) -> ThreadPoolExecutor:
        with self.lock:
            if self.pool is None or self.size != size:
                if self.pool is not None:
                    self.pool.shutdown(wait=True)
                self.pool, self.size = ThreadPoolExecutor(size, thread_name_prefix="eventdc-dcn"), size
                # One init job per worker (the barrier keeps each on its own thread). torch's thread
                # count is per thread for OpenMP/MKL, but set_num_threads also changes the default
                # that new threads start with: restore it for the caller.
                barrier, threads = threading.Barrier(size), torch.get_num_threads()
                list(self.pool.map(lambda _: (torch.set_num_threads(1), barrier.wait()), range(size)))
                torch.set_num_threads(threads)
            return self.pool

    @contextmanager
    def active(self):
        """Around a whole forward or backward: the workers get the caller's thread count, and the
        calling thread's own torch ops run single-threaded meanwhile, so that torch's OpenMP
        threads (which spin a few ms after each parallel op) do not compete with the workers."""
        self.threads = torch.get_num_threads()
        if self.threads == 1:
            yield
            return
        torch.set_num_threads(1)
        try:
            yield
        finally:
            torch.set_num_threads(self.threads)

    def run(self, job, count: int) -> list:
        """Inside :meth:`active`: ``job(worker_index)`` for ``count`` (<= threads) workers in
        parallel; their results, in order."""
        if count == 1:
            return [job(0)]
        return list(self.get(self.threads).map(job, range(count)))


_workers = _Workers()


# Kernel layout. A tile's samples are visited tap by tap (and offset group): first one vectorised
# pass over the tile's pixels turns positions into a corner index and fractions (``_corners``),
# then one pass per sample does the C-long work. Per-sample scalar work (floor, tests, index) costs
# as much as the channel loop when C is 32-64, and this way it runs 8-16 samples per instruction.
# The channel loops index flat 1-D views with unsigned integers: no slice objects per sample (each
# costs reference counting) and no negative-index wraparound tests, so they vectorise too.

@numba.njit(cache=True, nogil=True, inline="always")
def _corners(ys, xs, mask, has_mask, ch, lo, hi, limits, wp, c_all, first_channel, one, index, fy, fx, mw):
    """For pixels lo..hi of sample plane ``ch``: flat table index of the top-left corner (-1 where
    all 4 corners are outside the image: -1 <= y < H and -1 <= x < W fails), fractions, mask."""
    h_f, w_f = limits
    for i in range(hi - lo):
        y = ys[ch, lo + i]
        x = xs[ch, lo + i]
        inside = (y >= -one) & (y < h_f) & (x >= -one) & (x < w_f)
        y = min(max(y, -one), h_f)  # keeps the index arithmetic finite where the sample is outside
        x = min(max(x, -one), w_f)
        y0 = np.floor(y)
        x0 = np.floor(x)
        fy[i] = y - y0
        fx[i] = x - x0
        mw[i] = mask[ch, lo + i] if has_mask else one
        corner = ((np.int64(y0) + 1) * wp + np.int64(x0) + 1) * c_all + first_channel  # +1: the zero border
        index[i] = corner if inside else -1


@numba.njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})
def _tile_kernel(table, ys, xs, mask, has_mask, n_taps, lo, hi, limits, one, grad_cols, cols, need_cols,
                 grad_table, need_x, grad_ys, grad_xs, need_offset, grad_mask, need_mask):
    """One pass over the samples of output pixels lo..hi, for the forward (only ``need_cols``) and
    the backward pass:
    - ``need_cols``: the im2col columns, cols[i, k·C + g·Cg + c] = mask · bilinear(y, x)[g·Cg + c]
      (needed, and then written, whenever ``need_offset`` or ``need_mask``);
    - ``need_x``: the input gradient, added into ``grad_table`` (laid out as ``table``);
    - ``need_offset``/``need_mask``: position and mask gradients (into ``grad_ys``/``grad_xs``/
      ``grad_mask``, laid out as ``ys``).
    table (Hp, Wp, C): zero-bordered channels-last input; ys, xs (G·K, L): sampling positions, plane
    g·K + k for offset group g and tap k; mask (G·K, L); limits: (H, W) in the input dtype;
    grad_cols (tile, K·C): the gradient of the columns (its shape sets the row length; only read
    for the gradients).
    """
    n_planes = ys.shape[0]
    wp, c_all = table.shape[1], table.shape[2]
    n_groups = n_planes // n_taps
    cg = c_all // n_groups
    tab = table.reshape(-1)
    gtab = grad_table.reshape(-1)
    gcol = grad_cols.reshape(-1)
    out = cols.reshape(-1)
    n_c, right, down, row = np.uint64(cg), np.uint64(c_all), np.uint64(wp * c_all), np.uint64(grad_cols.shape[1])
    zero = one - one
    need_dots = need_offset or need_mask
    count = hi - lo
    index = np.empty(count, np.int64)
    fy, fx, mw = np.empty(count, ys.dtype), np.empty(count, ys.dtype), np.empty(count, ys.dtype)
    for ch in range(n_planes):
        g, k = ch // n_taps, ch % n_taps
        _corners(ys, xs, mask, has_mask, ch, lo, hi, limits, wp, c_all, g * cg, one, index, fy, fx, mw)
        col0 = np.uint64(k * c_all + g * cg)
        for i in range(count):
            o = np.uint64(i) * row + col0
            if index[i] < 0:
                # No corner inside the image: zero value and gradients (the gradients start at zero).
                if need_cols:
                    for c in range(n_c):
                        out[o + c] = zero
                continue
            p = np.uint64(index[i])
            ly, lx, m = fy[i], fx[i], mw[i]
            hy, hx = one - ly, one - lx
            w00, w01, w10, w11 = hy * hx, hy * lx, ly * hx, ly * lx
            if need_dots:  # (the backward always stores the columns: the corners are loaded once)
                s_val = zero
                s_y = zero
                s_x = zero
                for c in range(n_c):
                    a = tab[p + c]
                    b = tab[p + right + c]
                    d = tab[p + down + c]
                    e = tab[p + down + right + c]
                    gc = gcol[o + c]
                    v = w00 * a + w01 * b + w10 * d + w11 * e
                    out[o + c] = m * v
                    s_val += gc * v
                    s_y += gc * (hx * (d - a) + lx * (e - b))
                    s_x += gc * (hy * (b - a) + ly * (e - d))
                if need_offset:
                    grad_ys[ch, lo + i] = m * s_y
                    grad_xs[ch, lo + i] = m * s_x
                if need_mask:
                    grad_mask[ch, lo + i] = s_val
            elif need_cols:
                for c in range(n_c):
                    out[o + c] = m * (w00 * tab[p + c] + w01 * tab[p + right + c]
                                      + w10 * tab[p + down + c] + w11 * tab[p + down + right + c])
            w00, w01, w10, w11 = w00 * m, w01 * m, w10 * m, w11 * m
            if need_x:
                # One loop per corner: each is a plain a += s·b that vectorises.
                for c in range(n_c):
                    gtab[p + c] += w00 * gcol[o + c]
                for c in range(n_c):
                    gtab[p + right + c] += w01 * gcol[o + c]
                for c in range(n_c):
                    gtab[p + down + c] += w10 * gcol[o + c]
                for c in range(n_c):
                    gtab[p + down + right + c] += w11 * gcol[o + c]


@numba.njit(cache=True, nogil=True)
def _channels_first_rows(parts, dst, lo, hi):
    """dst[:, y, x] = sum over parts p of parts[p, y + 1, x + 1, :] for rows y in lo..hi: the
    per-worker input gradients (H+2, W+2, C), summed, cropped and permuted to (C, H, W) in one pass,
    in blocks of 16 pixels so that the strided side stays in L1 (torch's permuted copy in this
    direction runs ~3x slower)."""
    channels, width = dst.shape[0], dst.shape[2]
    for y in range(lo, hi):
        for x0 in range(0, width, 16):
            x1 = min(width, x0 + 16)
            for c in range(channels):
                for x in range(x0, x1):
                    total = parts[0, y + 1, x + 1, c]
                    for p in range(1, parts.shape[0]):
                        total += parts[p, y + 1, x + 1, c]
                    dst[c, y, x] = total


def _by_rows(rows: int, work) -> None:
    """``work(lo, hi)`` over row ranges covering 0..rows, split among the workers."""
    count = max(1, min(_workers.threads, rows // 8))
    _workers.run(lambda j: work(j * rows // count, (j + 1) * rows // count), count)


# The forward's unused gradient arguments of ``_tile_kernel``, per dtype.
_NOTHING = {np.dtype(t): (np.zeros((1, 1, 1), t), False, np.zeros((1, 1), t), np.zeros((1, 1), t), False,
                          np.zeros((1, 1), t), False) for t in (np.float32, np.float64)}


class _Plan(Shapes):
    """Shapes, sampling positions and numpy views shared by forward and backward."""

    def __init__(self, x: Tensor, offset: Tensor, mask: Tensor | None, weight: Tensor, stride, padding, dilation):
        super().__init__(x, offset, weight)
        kh, kw = self.kh, self.kw
        self.one = np.float32(1) if x.dtype == torch.float32 else np.float64(1)
        self.limits = (self.one * self.h, self.one * self.w)
        self.tile = max(1, TILE_BYTES // (x.element_size() * self.k * self.c))
        # Positions as torchvision forms them: integer base + offset, in the input dtype.
        base_y, base_x = (b.expand(self.k, self.ho, self.wo).reshape(self.k, self.l) for b in _base_grid(
            (self.ho, self.wo), (kh, kw), stride, padding, dilation, x.device, x.dtype))
        off = offset.detach().view(self.n, self.g, self.k, 2, self.l)
        self.ys = (off[:, :, :, 0] + base_y).reshape(self.n, self.g * self.k, self.l).numpy()
        self.xs = (off[:, :, :, 1] + base_x).reshape(self.n, self.g * self.k, self.l).numpy()
        self.has_mask = mask is not None
        self.mask = (mask.detach().reshape(self.n, self.g * self.k, self.l).contiguous().numpy() if self.has_mask
                     else np.zeros((self.n, 1, 1), self.one.dtype))
        self.weight_kc = weight.detach().permute(0, 2, 3, 1).reshape(self.c_out, self.k * self.c)

    def table(self, x: Tensor) -> np.ndarray:
        """Channels-last, 1-pixel zero-bordered input: (N, H+2, W+2, C), in one allocation and pass."""
        table = x.new_empty(self.n, self.h + 2, self.w + 2, self.c)
        for border in (table[:, 0], table[:, -1], table[:, :, 0], table[:, :, -1]):
            border.zero_()
        source = x.detach().permute(0, 2, 3, 1)
        _by_rows(self.h, lambda lo, hi: table[:, 1 + lo:1 + hi, 1:-1].copy_(source[:, lo:hi]))
        return table.numpy()

    @property
    def n_tiles(self) -> int:
        return -(-self.l // self.tile)

    def tiles(self):
        for lo in range(0, self.l, self.tile):
            yield lo, min(self.l, lo + self.tile)

    def geometry(self, b: int) -> tuple:
        """The kernels' arguments for image ``b`` after the table, up to the tile."""
        return (self.ys[b], self.xs[b], self.mask[b], self.has_mask, self.k)


class NumbaDeformConv2d(torch.autograd.Function):
    """``deform_conv2d`` without bias, groups == 1; arguments as ``TiledDeformConv2d``."""

    @staticmethod
    def forward(ctx, x, offset, mask, weight, stride, padding, dilation):
        with _workers.active():
            out = NumbaDeformConv2d._forward(x, offset, mask, weight, (stride, padding, dilation))
        ctx.save_for_backward(x, offset, mask, weight)
        ctx.conv_args = (stride, padding, dilation)
        return out

    @staticmethod
    def _forward(x, offset, mask, weight, conv_args) -> Tensor:
        plan = _Plan(x, offset, mask, weight, *conv_args)
        table = plan.table(x)
        out = x.new_empty(plan.n, plan.c_out, plan.ho, plan.wo)
        out_rows = out.view(plan.n, plan.c_out, plan.l)
        tiles = iter([(b, lo, hi) for b in range(plan.n) for lo, hi in plan.tiles()])

        def job(_):
            # Tiles are taken in turn (list iterators are thread-safe): no reductions, any order.
            cols = x.new_empty(plan.tile, plan.k * plan.c)
            cols_np = cols.numpy()
            for b, lo, hi in tiles:
                _tile_kernel(table[b], *plan.geometry(b), lo, hi, plan.limits, plan.one, cols_np, cols_np, True,
                             *_NOTHING[plan.one.dtype])
                # (C_out, tile) in cache, then straight into the NCHW output: no channels-last copy.
                out_rows[b, :, lo:hi].copy_(plan.weight_kc @ cols[:hi - lo].t())

        _workers.run(job, min(_workers.threads, plan.n * plan.n_tiles))
        return out

    @staticmethod
    @once_differentiable
    def backward(ctx, grad_out):
        x, offset, mask, weight = ctx.saved_tensors
        with _workers.active():
            return NumbaDeformConv2d._backward(grad_out, x, offset, mask, weight, ctx.conv_args,
                                               ctx.needs_input_grad[:4]) + (None, None, None)

    @staticmethod
    def _backward(grad_out, x, offset, mask, weight, conv_args, needs) -> tuple:
        plan = _Plan(x, offset, mask, weight, *conv_args)
        need_x, need_offset, need_mask, need_weight = needs
        need_mask = need_mask and mask is not None
        table = plan.table(x)
        grad_rows = grad_out.reshape(plan.n, plan.c_out, plan.l)  # tiles of it are (C_out, tile) views
        grad_x = x.new_empty(x.shape) if need_x else None
        # Position gradients (N, 2, G·K, L): d/dy and d/dx of each sample, i.e. of its offset.
        grad_pos = x.new_zeros((plan.n, 2, *plan.ys.shape[1:]) if need_offset else (1, 2, 1, 1))
        grad_mask = x.new_zeros(plan.mask.shape) if need_mask else x.new_zeros(1, 1, 1)
        workers = min(_workers.threads, plan.n_tiles)
        kc = plan.k * plan.c

        def job(worker: int, b: int):
            # Tiles worker, worker + workers, ... of image b: a fixed split, so that the per-worker
            # sums (input and weight gradients) and hence the result do not depend on timing.
            grad_cols = x.new_empty(plan.tile, kc)
            cols = x.new_empty(plan.tile, kc)  # written even when grad_weight is not needed
            grad_table = grad_tables[worker]
            if need_x and b:
                grad_table.zero_()
            grad_weight_kc = torch.zeros_like(plan.weight_kc) if need_weight else None
            g_pos = grad_pos[b if need_offset else 0].numpy()
            g_mask = grad_mask[b if need_mask else 0].numpy()
            for lo, hi in list(plan.tiles())[worker::workers]:
                g_out = grad_rows[b, :, lo:hi]
                torch.mm(g_out.t(), plan.weight_kc, out=grad_cols[:hi - lo])
                _tile_kernel(table[b], *plan.geometry(b), lo, hi, plan.limits, plan.one,
                             grad_cols.numpy(), cols.numpy(), True, grad_table.numpy(), need_x,
                             g_pos[0], g_pos[1], need_offset, g_mask, need_mask)
                if need_weight:
                    grad_weight_kc.addmm_(g_out, cols[:hi - lo])
            return grad_weight_kc

        grad_tables = x.new_zeros((workers, *table.shape[1:]) if need_x else (workers, 1, 1, 1))
        grad_weight_kc = torch.zeros_like(plan.weight_kc) if need_weight else None
        for b in range(plan.n):
            parts = _workers.run(lambda worker: job(worker, b), workers)
            if need_x:
                tables_np, grad_x_np = grad_tables.numpy(), grad_x[b].numpy()
                _by_rows(plan.h, lambda lo, hi: _channels_first_rows(tables_np, grad_x_np, lo, hi))
            if need_weight:
                for part in parts:
                    grad_weight_kc += part
        grad_weight = None
        if need_weight:
            grad_weight = grad_weight_kc.view(plan.c_out, *weight.shape[2:], plan.c).permute(0, 3, 1, 2)
        grad_offset = None
        if need_offset:  # (N, 2, G·K, L) -> (N, G·K, 2, L): the (dy, dx) pairs of the offset layout
            grad_offset = grad_pos.transpose(1, 2).reshape(offset.shape)
        return grad_x, grad_offset, grad_mask.view(mask.shape) if need_mask else None, grad_weight
