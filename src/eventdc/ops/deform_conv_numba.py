"""The optional numba fast path of ``deform_conv2d`` (``backend="numba"``): fused CPU kernels.

Why: the pure-PyTorch tiled path (``deform_conv_tiled.py``) spends most of its time in separate
memory passes (index arithmetic, gather, weighting, and above all PyTorch's row scatter in the
backward). Here each of those is one numba loop over the samples of a tile of output pixels:
- forward: ``_columns_kernel`` writes the tile's bilinear × mask im2col columns, a (tile, K·C)
  matrix, pixel by pixel; their product with the (C_out, K·C) weights (+ bias) goes through oneDNN's
  matmul (``deform_conv_tiled.columns_times_weight``), copied into the output (NCHW, or channels-last like
  the input);
- backward: ``grad_cols = grad_out_tile @ W`` (``deform_conv_tiled.matmul``), then ONE ``_tile_kernel`` pass per tile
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

Memory: the sampling positions are formed inside the kernels from the offsets (no K×L position
planes), and the large scratch buffers (the table, its per-worker gradients, the tiles' columns)
are kept per thread and reused (:class:`_Scratch`): on the reference machine, writing a freshly
allocated 17 MB buffer costs ~8 ms more than a reused one (page faults), about half a conv at
(1, 32, 256, 512).

Applies to CPU float32/float64 with conv groups == 1 (:func:`supports`); ``deform_conv2d`` falls
back to the pure-PyTorch paths elsewhere. The kernels are compiled on first use per dtype and
cached on disk (``cache=True``), so later processes only load them (about a second).
"""

from __future__ import annotations

import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager

import numba
import numpy as np
import torch
from torch import Tensor
from torch.autograd.function import once_differentiable

from eventdc.ops.deform_conv_tiled import Shapes, columns_times_weight, matmul, tap_major_weight

# Bytes of im2col columns per tile: the tile's columns, its grad_cols and a core's share of the
# input stay in L2 (1-2 MiB per core on the machines measured) while the matmuls read them.
TILE_BYTES = 1 << 20
# The forward's tiles: its columns are written once and read once by the product with the weights,
# whose efficiency grows with the tile (they then sit in L3, not L2). With that product as oneDNN's
# convolution, 4 MiB made the forward 5-16 % faster than 2 MiB at benchmarks/deform_conv.py's four
# shapes on a 2-core AMD EPYC, and 8 MiB no faster than 4 (a throwaway timing, side by side in one process).
FORWARD_TILE_BYTES = 4 << 20

# A forward whose columns would save the workers less than this many values (N·L·K·C·(1 - 1/T)
# with T threads) runs without them: the calling thread writes the columns, torch's own threads
# run the products with the weights. Why: after any parallel torch op, torch's OpenMP threads
# spin-wait (libgomp's default), so for that long the workers share the cores with them.
# benchmarks/deform_conv_schedules.py measures both schedules right after a conv. On the 2-core
# x86_64 VM of the sessions before 2026-12-24 evening (BENCHMARKS.md): (1, 64, 64, 192) [3.5 M
# values] 18.1 ms on the calling thread vs 20.2 ms with workers, (1, 128, 32, 96) [1.8 M] 15.2 vs
# 18.1, but (1, 64, 128, 384) [14 M] 78.9 vs 58.1; on a 2-core AMD EPYC, with the products as
# convolutions, 9.0 vs 11.5, 5.5 vs 9.3 and 36.6 vs 33.5.
SERIAL_COLUMN_VALUES = 8 << 20

# Scratch buffers up to this size are kept (per thread) for the next call; larger ones are freed.
SCRATCH_BYTES = 64 << 20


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
    the GIL released, then a single-threaded product with the weights on its own tile): no barriers
    and no spinning between tiles.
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
        """Around a whole parallel forward or a backward: the workers get the caller's thread count, and the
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


class _Scratch(threading.local):
    """Reusable per-thread buffers, one per name and dtype, grown as needed up to SCRATCH_BYTES.

    Only for memory that never leaves a call (the table, gradient accumulators, tile columns).
    Thread-local, so concurrent calls from different threads and the workers never share one.
    """

    def __init__(self) -> None:
        self.buffers: dict[tuple[str, torch.dtype], Tensor] = {}

    def get(self, name: str, shape: tuple[int, ...], dtype: torch.dtype) -> Tensor:
        numel = math.prod(shape)
        if numel * dtype.itemsize > SCRATCH_BYTES:
            self.buffers.pop((name, dtype), None)
            return torch.empty(shape, dtype=dtype)
        buffer = self.buffers.get((name, dtype))
        if buffer is None or buffer.numel() < numel:
            buffer = self.buffers[name, dtype] = torch.empty(numel, dtype=dtype)
        return buffer[:numel].view(shape)


_scratch = _Scratch()


# Kernel layout. For each tap (and offset group), one vectorised pass over the tile's pixels first
# turns positions into a corner index and fractions (``_corners``); then the per-sample C-long work
# runs, tap by tap in the backward, pixel by pixel in the forward (``_columns_kernel``). Per-sample
# scalar work (floor, tests, index) costs as much as the channel loop when C is 32-64, and this way
# it runs 8-16 samples per instruction.
# The channel loops index flat 1-D views with unsigned integers: no slice objects per sample (each
# costs reference counting) and no negative-index wraparound tests, so they vectorise too.

@numba.njit(cache=True, nogil=True, inline="always")
def _corners(offset, mask, has_mask, ch, tap_y, tap_x, base_y, base_x, lo, limits, wp, c_all, first_channel, one,
             index, fy, fx, mw):
    """For the tile's pixels (from ``lo``) in sample plane ``ch``: flat table index of the top-left
    corner (-1 where all 4 corners are outside the image: -1 <= y < H and -1 <= x < W fails),
    fractions, mask. Positions as torchvision forms them: integer base + offset, in the input dtype
    (base_y + tap_y is an exact integer)."""
    h_f, w_f = limits
    for i in range(index.shape[0]):
        y = (base_y[i] + tap_y) + offset[ch, 0, lo + i]
        x = (base_x[i] + tap_x) + offset[ch, 1, lo + i]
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


@numba.njit(cache=True, nogil=True, inline="always")
def _undeformed(geometry, lo, count, dtype):
    """Undeformed positions, as exact integers in the input dtype: the rows and columns of output
    pixels lo..lo+count at tap (0, 0), and each tap's shift from there."""
    n_taps, kw, wo, stride_h, stride_w, pad_h, pad_w, dilation_h, dilation_w = geometry
    base_y, base_x = np.empty(count, dtype), np.empty(count, dtype)
    out_y, out_x = lo // wo, lo % wo
    for i in range(count):
        base_y[i] = out_y * stride_h - pad_h
        base_x[i] = out_x * stride_w - pad_w
        out_x += 1
        if out_x == wo:
            out_x, out_y = 0, out_y + 1
    tap_y, tap_x = np.empty(n_taps, dtype), np.empty(n_taps, dtype)
    for k in range(n_taps):
        tap_y[k] = (k // kw) * dilation_h
        tap_x[k] = (k % kw) * dilation_w
    return base_y, base_x, tap_y, tap_x


@numba.njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})
def _columns_kernel(table, offset, mask, has_mask, geometry, lo, hi, limits, one, cols):
    """The forward's im2col columns of output pixels lo..hi: cols[i, k·C + g·Cg + c] = mask ·
    bilinear(y, x)[g·Cg + c], arguments as :func:`_tile_kernel`.

    Unlike the backward, it visits the samples pixel by pixel (all taps of a pixel, then the next):
    each column row is written in order and neighbouring pixels' taps read the same table rows, so
    both stay in L1. Plane by plane, every tap streams the tile's table rows through L1 again
    (measured 15-30 % slower for the forward; the backward's extra per-sample reads and scatters
    make its order matter less).
    """
    n_taps = geometry[0]
    n_planes = offset.shape[0]
    wp, c_all = table.shape[1], table.shape[2]
    cg = c_all // (n_planes // n_taps)
    tab = table.reshape(-1)
    out = cols.reshape(-1)
    n_c, right, down, row = np.uint64(cg), np.uint64(c_all), np.uint64(wp * c_all), np.uint64(cols.shape[1])
    zero = one - one
    count = hi - lo
    index = np.empty((n_planes, count), np.int64)
    fy, fx, mw = (np.empty((n_planes, count), offset.dtype), np.empty((n_planes, count), offset.dtype),
                  np.empty((n_planes, count), offset.dtype))
    base_y, base_x, tap_y, tap_x = _undeformed(geometry, lo, count, offset.dtype)
    column = np.empty(n_planes, np.uint64)
    for ch in range(n_planes):
        g, k = ch // n_taps, ch % n_taps
        _corners(offset, mask, has_mask, ch, tap_y[k], tap_x[k], base_y, base_x, lo, limits, wp, c_all, g * cg,
                 one, index[ch], fy[ch], fx[ch], mw[ch])
        column[ch] = k * c_all + g * cg
    for i in range(count):
        for ch in range(n_planes):
            o = np.uint64(i) * row + column[ch]
            if index[ch, i] < 0:
                for c in range(n_c):
                    out[o + c] = zero
                continue
            p = np.uint64(index[ch, i])
            ly, lx, m = fy[ch, i], fx[ch, i], mw[ch, i]
            hy, hx = one - ly, one - lx
            w00, w01, w10, w11 = m * hy * hx, m * hy * lx, m * ly * hx, m * ly * lx
            for c in range(n_c):
                out[o + c] = (w00 * tab[p + c] + w01 * tab[p + right + c]
                              + w10 * tab[p + down + c] + w11 * tab[p + down + right + c])


@numba.njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})
def _tile_kernel(table, offset, mask, has_mask, geometry, lo, hi, limits, one, grad_cols, cols,
                 grad_table, need_x, grad_offset, need_offset, grad_mask, need_mask):
    """The backward's one pass over the samples of output pixels lo..hi, plane by plane:
    - the im2col columns, as :func:`_columns_kernel` writes them (for the weight gradient);
    - ``need_x``: the input gradient, added into ``grad_table`` (laid out as ``table``);
    - ``need_offset``/``need_mask``: offset and mask gradients (into ``grad_offset``/``grad_mask``,
      laid out as ``offset``/``mask``; every sample's entry is written).
    table (Hp, Wp, C): zero-bordered channels-last input; offset (G·K, 2, L): the (dy, dx) of sample
    plane g·K + k for offset group g and tap k; mask (G·K, L); geometry: (K, kw, Wo, stride_h,
    stride_w, pad_h, pad_w, dilation_h, dilation_w); limits: (H, W) in the input dtype;
    grad_cols (tile, K·C): the gradient of the columns (its shape sets the row length; only read
    for the gradients).
    """
    n_taps = geometry[0]
    n_planes = offset.shape[0]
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
    fy, fx, mw = np.empty(count, offset.dtype), np.empty(count, offset.dtype), np.empty(count, offset.dtype)
    base_y, base_x, tap_y, tap_x = _undeformed(geometry, lo, count, offset.dtype)
    for ch in range(n_planes):
        g, k = ch // n_taps, ch % n_taps
        _corners(offset, mask, has_mask, ch, tap_y[k], tap_x[k], base_y, base_x, lo, limits, wp, c_all, g * cg,
                 one, index, fy, fx, mw)
        col0 = np.uint64(k * c_all + g * cg)
        for i in range(count):
            o = np.uint64(i) * row + col0
            if index[i] < 0:
                # No corner inside the image: zero value and gradients.
                for c in range(n_c):
                    out[o + c] = zero
                if need_offset:
                    grad_offset[ch, 0, lo + i] = zero
                    grad_offset[ch, 1, lo + i] = zero
                if need_mask:
                    grad_mask[ch, lo + i] = zero
                continue
            p = np.uint64(index[i])
            ly, lx, m = fy[i], fx[i], mw[i]
            hy, hx = one - ly, one - lx
            w00, w01, w10, w11 = hy * hx, hy * lx, ly * hx, ly * lx
            if need_dots:  # the columns and the dot products from one load of the corners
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
                    grad_offset[ch, 0, lo + i] = m * s_y
                    grad_offset[ch, 1, lo + i] = m * s_x
                if need_mask:
                    grad_mask[ch, lo + i] = s_val
            else:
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
    in blocks of 16 pixels: first the block's sums along the channels (contiguous reads, vector
    adds) into a small buffer, then its transpose into 16-pixel runs of each channel plane: the same
    sums in the same order as one pixel at a time, without that loop's strided reads (BENCHMARKS.md,
    "Then the input gradient's reduction in blocks", for the backward's time)."""
    channels, width = dst.shape[0], dst.shape[2]
    block = np.empty((16, channels), dst.dtype)
    for y in range(lo, hi):
        for x0 in range(0, width, 16):
            n = min(width, x0 + 16) - x0
            for i in range(n):
                for c in range(channels):
                    block[i, c] = parts[0, y + 1, x0 + i + 1, c]
                for p in range(1, parts.shape[0]):
                    for c in range(channels):
                        block[i, c] += parts[p, y + 1, x0 + i + 1, c]
            for c in range(channels):
                for i in range(n):
                    dst[c, y, x0 + i] = block[i, c]


@numba.njit(cache=True, nogil=True)
def _channels_last_rows(src, dst, lo, hi):
    """dst[b, y + 1, x + 1, :] = src[b, :, y, x] for rows y in lo..hi of every image b: the input
    (N, C, H, W) into the zero-bordered table (N, H+2, W+2, C). Channel by channel along a row: the
    reads are contiguous and the row's writes (W·C values) stay in L2. It replaces torch's permuted
    copy_; on the calling thread alone it is about as fast as that copy_ on all of torch's threads
    (benchmarks/deform_conv.py's third table)."""
    images, channels, width = src.shape[0], src.shape[1], src.shape[3]
    for b in range(images):
        for y in range(lo, hi):
            for c in range(channels):
                for x in range(width):
                    dst[b, y + 1, x + 1, c] = src[b, c, y, x]


def _by_rows(rows: int, work) -> None:
    """``work(lo, hi)`` over row ranges covering 0..rows, split among the workers."""
    count = max(1, min(_workers.threads, rows // 8))
    _workers.run(lambda j: work(j * rows // count, (j + 1) * rows // count), count)


class _Plan(Shapes):
    """Shapes and numpy views shared by forward and backward."""

    def __init__(self, x: Tensor, offset: Tensor, mask: Tensor | None, weight: Tensor, stride, padding, dilation):
        super().__init__(x, offset, weight)
        self.one = np.float32(1) if x.dtype == torch.float32 else np.float64(1)
        self.limits = (self.one * self.h, self.one * self.w)
        self.tile = max(1, TILE_BYTES // (x.element_size() * self.k * self.c))
        self.forward_tile = max(1, FORWARD_TILE_BYTES // (x.element_size() * self.k * self.c))
        self.conv_geometry = (self.k, self.kw, self.wo, *stride, *padding, *dilation)
        self.offset = offset.detach().reshape(self.n, self.g * self.k, 2, self.l).numpy()
        self.has_mask = mask is not None
        self.mask = (mask.detach().reshape(self.n, self.g * self.k, self.l).numpy() if self.has_mask
                     else np.zeros((self.n, 1, 1), self.one.dtype))
        self.weight_kc = tap_major_weight(weight.detach())
        self._images: dict[int, tuple] = {}

    def serial_forward(self, threads: int) -> bool:
        """Whether the forward writes the columns on the calling thread (see SERIAL_COLUMN_VALUES)."""
        return threads == 1 or self.n * self.l * self.k * self.c * (1 - 1 / threads) < SERIAL_COLUMN_VALUES

    def table(self, x: Tensor, parallel: bool = True) -> np.ndarray:
        """Channels-last, 1-pixel zero-bordered input (N, H+2, W+2, C) in a scratch buffer, one pass
        (split among the workers when ``parallel``, else on the calling thread)."""
        table = _scratch.get("table", (self.n, self.h + 2, self.w + 2, self.c), x.dtype)
        for border in (table[:, 0], table[:, -1], table[:, :, 0], table[:, :, -1]):
            border.zero_()
        table_np = table.numpy()
        if x.is_contiguous(memory_format=torch.channels_last):  # already the table's layout: a row copy
            table[:, 1:-1, 1:-1].copy_(x.detach().permute(0, 2, 3, 1))
            return table_np
        source = x.detach().contiguous().numpy()
        if parallel:
            _by_rows(self.h, lambda lo, hi: _channels_last_rows(source, table_np, lo, hi))
        else:
            _channels_last_rows(source, table_np, 0, self.h)
        return table_np

    def n_tiles(self, tile: int) -> int:
        return -(-self.l // tile)

    def tiles(self, tile: int):
        for lo in range(0, self.l, tile):
            yield lo, min(self.l, lo + tile)

    def geometry(self, b: int) -> tuple:
        """The kernels' arguments for image ``b`` after the table, up to the tile. (Copied, once per
        image, only where the caller's offset or mask is not contiguous within an image.)"""
        if b not in self._images:  # (workers may race here: both compute the same tuple)
            self._images[b] = (np.ascontiguousarray(self.offset[b]), np.ascontiguousarray(self.mask[b]),
                               self.has_mask, self.conv_geometry)
        return self._images[b]


class NumbaDeformConv2d(torch.autograd.Function):
    """``deform_conv2d`` with groups == 1; arguments as ``TiledDeformConv2d`` plus the bias (or None)."""

    @staticmethod
    def forward(ctx, x, offset, mask, weight, bias, stride, padding, dilation):
        plan = _Plan(x, offset, mask, weight, stride, padding, dilation)
        if plan.serial_forward(torch.get_num_threads()):
            out = NumbaDeformConv2d._forward(plan, x, bias, parallel=False)
        else:
            with _workers.active():
                out = NumbaDeformConv2d._forward(plan, x, bias, parallel=True)
        ctx.save_for_backward(x, offset, mask, weight)
        ctx.conv_args = (stride, padding, dilation)
        return out

    @staticmethod
    def _forward(plan: _Plan, x: Tensor, bias: Tensor | None, parallel: bool) -> Tensor:
        """``parallel``: the worker threads take whole tiles (inside ``_workers.active()``); else this
        thread writes every tile's columns and torch's own threads run the products with the weights."""
        table = plan.table(x, parallel)
        if x.is_contiguous(memory_format=torch.channels_last):  # then so is the output: no transposing copy
            out = x.new_empty(plan.n, plan.ho, plan.wo, plan.c_out).permute(0, 3, 1, 2)
        else:
            out = x.new_empty(plan.n, plan.c_out, plan.ho, plan.wo)
        out_rows = out.flatten(2)  # (N, C_out, L), a view in either layout
        tiles = iter([(b, lo, hi) for b in range(plan.n) for lo, hi in plan.tiles(plan.forward_tile)])
        # Detached: grad mode is per thread, and on the workers it is on, so a bias that requires grad would
        # make the product track it (as plan.weight_kc is detached for the same reason).
        bias = None if bias is None else bias.detach()

        def job(_):
            # Tiles are taken in turn (list iterators are thread-safe): no reductions, any order.
            cols = _scratch.get("cols", (plan.forward_tile, plan.k * plan.c), x.dtype)
            cols_np = cols.numpy()
            for b, lo, hi in tiles:
                _columns_kernel(table[b], *plan.geometry(b), lo, hi, plan.limits, plan.one, cols_np)
                columns_times_weight(cols[:hi - lo], plan.weight_kc, bias, out_rows[b, :, lo:hi])

        if parallel:
            _workers.run(job, min(_workers.threads, plan.n * plan.n_tiles(plan.forward_tile)))
        else:
            job(0)
        return out

    @staticmethod
    @once_differentiable
    def backward(ctx, grad_out):
        x, offset, mask, weight = ctx.saved_tensors
        needs = ctx.needs_input_grad
        with _workers.active():
            grads = NumbaDeformConv2d._backward(grad_out, x, offset, mask, weight, ctx.conv_args, needs[:4])
        grad_bias = grad_out.sum((0, 2, 3)) if needs[4] else None
        return grads + (grad_bias, None, None, None)

    @staticmethod
    def _backward(grad_out, x, offset, mask, weight, conv_args, needs) -> tuple:
        plan = _Plan(x, offset, mask, weight, *conv_args)
        need_x, need_offset, need_mask, need_weight = needs
        need_mask = need_mask and mask is not None
        table = plan.table(x)
        grad_rows = grad_out.reshape(plan.n, plan.c_out, plan.l)  # tiles of it are (C_out, tile) views
        grad_x = x.new_empty(x.shape) if need_x else None
        # Written at every sample by the kernel, in the offset and mask layouts.
        grad_offset = x.new_empty(offset.shape) if need_offset else x.new_empty(1, 1, 1, 1)
        grad_mask = x.new_empty(mask.shape) if need_mask else x.new_empty(1, 1, 1)
        grad_offset_np = grad_offset.view(plan.offset.shape if need_offset else (1, 1, 1, 1)).numpy()
        grad_mask_np = grad_mask.view(plan.mask.shape if need_mask else (1, 1, 1)).numpy()
        workers = min(_workers.threads, plan.n_tiles(plan.tile))
        kc = plan.k * plan.c

        def job(worker: int, b: int):
            # Tiles worker, worker + workers, ... of image b: a fixed split, so that the per-worker
            # sums (input and weight gradients) and hence the result do not depend on timing.
            cols = _scratch.get("cols", (plan.tile, kc), x.dtype)  # written even when grad_weight is not needed
            grad_table = grad_tables[worker]
            if need_x:
                grad_table.zero_()
            grad_weight_kc = torch.zeros_like(plan.weight_kc) if need_weight else None
            g_offset = grad_offset_np[b if need_offset else 0]
            g_mask = grad_mask_np[b if need_mask else 0]
            for lo, hi in list(plan.tiles(plan.tile))[worker::workers]:
                g_out = grad_rows[b, :, lo:hi]
                grad_cols = matmul(g_out.t(), plan.weight_kc)  # (tile, K·C)
                _tile_kernel(table[b], *plan.geometry(b), lo, hi, plan.limits, plan.one,
                             grad_cols.numpy(), cols.numpy(), grad_table.numpy(), need_x,
                             g_offset, need_offset, g_mask, need_mask)
                if need_weight:
                    grad_weight_kc += matmul(g_out, cols[:hi - lo])
            return grad_weight_kc

        grad_tables = _scratch.get("grad_tables", (workers, *table.shape[1:]) if need_x else (workers, 1, 1, 1),
                                   x.dtype)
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
        return (grad_x, grad_offset if need_offset else None, grad_mask if need_mask else None, grad_weight)
