"""Deformable conv on CPU: F.conv2d vs torchvision.ops.deform_conv2d vs eventdc.ops.deform_conv2d
(its pure-PyTorch backend, "torch", and the numba backend, "numba", the default).

Run: ``.venv/bin/python benchmarks/deform_conv.py [--repeats 5] [--threads N]``

Every timing is the median of ``--repeats`` rounds after a warm-up round; each round times the four
kernels one after another (round-robin), in one process on the same tensors (3x3 kernel, C->C
channels, DCNv2 with a mask, offsets ~ N(0, 1) px). Backward is the time of ``out.backward(g)``
for all inputs that need grads: input and weight for the conv; input, offset, mask and weight for
the deformable ones.

``--threads`` sets torch's thread count; the numba backend runs that many worker threads too, so
every column uses the same number of cores. Compare ratios only from one run (one machine, one
thread count): on a machine busy with other jobs the 2-thread timings of every kernel suffer, and
the conv (OpenMP, barrier-synchronised) most. The numba backend's worker threads also share the
cores with torch's OpenMP threads while those spin-wait after the previous kernel's parallel ops
(libgomp's default; ``GOMP_SPINCOUNT=10000`` in the environment shortens it); the header line
says which setting a run used. The numba kernels compile on their first call on a
machine (a few seconds, then cached on disk); the warm-up run absorbs that.

A second table says what bounds the numba backend (docs/model.md): per output pixel, the conv's
FLOPs against the bytes the numba kernels move to and from memory (:func:`traffic`), and those
bytes at the machine's copy bandwidth (a 256 MiB ``Tensor.copy_``, measured first), next to the
conv's time.

A third table splits the numba forward as its serial schedule runs it (:func:`forward_parts`): the
channels-last table (the numba kernel, and torch's permuted ``copy_`` it replaced, side by side), the
im2col columns, and their product with the weights, as the backend runs it (oneDNN's matmul), as
``torch.mm`` (MKL's sgemm) and as the oneDNN convolution of the columns it replaced on 2026-12-25, with
GFLOP/s, next to the conv.

A fourth table times the numba backward's parts per tile on one thread, as each of its workers runs
them (:func:`backward_products`): its two products through oneDNN's matmul, as the backend forms them,
and as the ``torch.mm`` / ``addmm_`` they replaced, with GFLOP/s; the one numba pass that forms the
input, offset and mask gradients and recomputes the columns; the three together on one thread against
the whole numba backward of the first table (with all its threads); and the conv's backward.

A fifth table times the forward's product with the weights as each schedule runs it
(:func:`product_schedules`): on one thread, split between the backend's worker threads, and tile by tile
with torch's own threads, with GFLOP/s, next to the conv.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numba
import numpy as np
import torch
import torch.nn.functional as F
import torchvision.ops

from eventdc.ops import deform_conv2d
from eventdc.runtime.device import cpu_name

SHAPES = [(1, 64, 64, 192), (1, 128, 32, 96), (1, 64, 128, 384), (1, 32, 256, 512)]


def _once(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return (time.perf_counter() - t0) * 1e3


def _round_robin(parts: dict, repeats: int, pause_s: float = 0.0) -> dict[str, float]:
    """Median ms of each of ``parts``' callables over ``repeats`` rounds, each round timing every part once
    (round 0 warms up), ``pause_s`` before each."""
    samples: dict[str, list[float]] = {name: [] for name in parts}
    for round_index in range(repeats + 1):
        for name, fn in parts.items():
            time.sleep(pause_s)
            elapsed = _once(fn)
            if round_index:
                samples[name].append(elapsed)
    return {name: statistics.median(times) for name, times in samples.items()}


def bench_shape(shape: tuple[int, int, int, int], repeats: int) -> dict[str, float]:
    n, c, h, w = shape
    gen = torch.Generator().manual_seed(0)
    x = torch.randn(n, c, h, w, generator=gen)
    weight = torch.randn(c, c, 3, 3, generator=gen) * 0.05
    bias = torch.zeros(c)
    offset = torch.randn(n, 18, h, w, generator=gen)
    mask = torch.rand(n, 9, h, w, generator=gen)
    grad_out = torch.randn(n, c, h, w, generator=gen)

    def conv(*args):
        return F.conv2d(args[0], args[1], bias, padding=1)

    def tv(*args):
        return torchvision.ops.deform_conv2d(args[0], args[2], args[1], bias, padding=(1, 1), mask=args[3])

    def ours(*args):
        return deform_conv2d(args[0], args[2], args[1], bias, padding=1, mask=args[3], backend="torch")

    def ours_numba(*args):  # the default backend
        return deform_conv2d(args[0], args[2], args[1], bias, padding=1, mask=args[3])

    kernels = {"conv": (conv, (x, weight)), "torchvision": (tv, (x, weight, offset, mask)),
               "torch": (ours, (x, weight, offset, mask)), "numba": (ours_numba, (x, weight, offset, mask))}
    leaves = {name: [t.detach().requires_grad_() for t in inputs] for name, (_, inputs) in kernels.items()}

    def fwd_bwd(fn, args):
        fn(*args).backward(grad_out)
        for t in args:
            t.grad = None

    # Round-robin: every round times each kernel once, so a burst of load on the shared machine
    # hits all kernels of that round instead of one kernel's whole series. Round 0 is the warm-up.
    samples: dict[str, list[float]] = {}
    for round_index in range(repeats + 1):
        for name, (fn, inputs) in kernels.items():
            with torch.no_grad():
                fwd = _once(lambda: fn(*inputs))
            graph = _once(lambda: fn(*leaves[name]))
            both = _once(lambda: fwd_bwd(fn, leaves[name]))
            if round_index:
                for key, value in (("fwd", fwd), ("graph", graph), ("both", both)):
                    samples.setdefault(f"{name}_{key}", []).append(value)
    results = {}
    for name in kernels:
        results[f"{name}_fwd"] = statistics.median(samples[f"{name}_fwd"])
        # Backward alone: the forward+backward time minus the forward (with graph) time.
        results[f"{name}_bwd"] = max(statistics.median(samples[f"{name}_both"])
                                     - statistics.median(samples[f"{name}_graph"]), 0.0)
    return results


def traffic(shape: tuple[int, int, int, int], threads: int, kernel: int = 3) -> dict[str, float]:
    """Per output pixel (stride 1, C -> C channels, float32): the conv's FLOPs, and the bytes the
    numba kernels read and write in memory, counting each array once per pass (the tiles' im2col
    columns stay in L2 and are not counted).

    Forward: x read and its channels-last copy written and read (3C), offsets and mask (3K), the
    output (C). Backward: the copy again (3C), grad_out twice (2C: the column gradient and the
    weight gradient), offsets and mask read and their gradients written (6K), each worker's
    input-gradient table zeroed, scattered into and summed (3TC), grad_x written (C).
    """
    _, c, _, _ = shape
    k = kernel * kernel
    return {"flops": 2.0 * c * c * k, "fwd_bytes": 4.0 * (3 * c + 3 * k + c),
            "bwd_bytes": 4.0 * (3 * c + 2 * c + 6 * k + 3 * threads * c + c)}


def copy_bandwidth_gbs(mib: int = 256, repeats: int = 5) -> float:
    """Bytes read plus written per second by ``Tensor.copy_`` of ``mib`` MiB (median of ``repeats``)."""
    src = torch.ones(mib << 18)
    dst = torch.empty_like(src)
    dst.copy_(src)  # first touch of dst
    times = [_once(lambda: dst.copy_(src)) for _ in range(repeats)]
    return 2 * src.numel() * 4 / (statistics.median(times) / 1e3) / 1e9


def forward_parts(shape: tuple[int, int, int, int], repeats: int) -> dict[str, float]:
    """The numba forward's parts on the calling thread (torch's threads for the products), median ms
    of ``repeats`` round-robin rounds: the channels-last table by the numba kernel and by torch's
    permuted ``copy_`` (what it replaced), the im2col columns of every tile, and the columns' product
    with the weights as the backend forms it, as ``torch.mm`` and as the convolution it replaced."""
    from eventdc.ops import deform_conv_numba as kernels

    n, c, h, w = shape
    gen = torch.Generator().manual_seed(0)
    x, weight = torch.randn(n, c, h, w, generator=gen), torch.randn(c, c, 3, 3, generator=gen) * 0.05
    offset, mask = torch.randn(n, 18, h, w, generator=gen), torch.rand(n, 9, h, w, generator=gen)
    plan = kernels._Plan(x, offset, mask, weight, (1, 1), (1, 1), (1, 1))
    table = plan.table(x, parallel=False)
    border = torch.zeros(n, h + 2, w + 2, c)
    cols = torch.empty(plan.forward_tile, plan.k * plan.c)
    out = torch.empty(n, c, plan.l)
    tiles = [(b, lo, hi) for b in range(n) for lo, hi in plan.tiles(plan.forward_tile)]

    def columns():
        for b, lo, hi in tiles:
            kernels._columns_kernel(table[b], *plan.geometry(b), lo, hi, plan.limits, plan.one, cols.numpy())

    def product():
        for b, lo, hi in tiles:
            kernels.columns_times_weight(cols[:hi - lo], plan.weight_kc, None, out[b, :, lo:hi])

    def matmul():
        for b, lo, hi in tiles:
            torch.mm(plan.weight_kc, cols[:hi - lo].t(), out=out[b, :, lo:hi])

    kernel = weight.reshape(c, c, 1, plan.k)

    def conv_form():  # the product until 2026-12-25: oneDNN's conv of the columns as a (1, C, 1, t·K) image
        for b, lo, hi in tiles:
            image = cols[:hi - lo].view(1, 1, (hi - lo) * plan.k, c).permute(0, 3, 1, 2)
            out[b, :, lo:hi].copy_(F.conv2d(image, kernel, stride=(1, plan.k))[0, :, 0])

    parts = {"table": lambda: plan.table(x, parallel=False),
             "torch copy_": lambda: border[:, 1:-1, 1:-1].copy_(x.permute(0, 2, 3, 1)),
             "columns": columns, "product": product, "matmul": matmul, "conv form": conv_form}
    return _round_robin(parts, repeats)


def backward_products(shape: tuple[int, int, int, int], repeats: int) -> dict[str, float]:
    """The numba backward's parts per tile, over every tile of one image, on one thread (as each worker
    runs them), median ms of ``repeats`` round-robin rounds: the columns' gradient (output gradientᵀ
    times the weights) and the weight gradient (output gradient times the columns), each through
    :func:`eventdc.ops.deform_conv_tiled.matmul` (oneDNN's matmul) and as ``torch.mm`` / ``addmm_``
    (MKL's sgemm, which it replaced); and the one pass of ``_tile_kernel`` that forms the input, offset
    and mask gradients and the columns."""
    from eventdc.ops import deform_conv_numba as kernels
    from eventdc.ops.deform_conv_tiled import matmul

    n, c, h, w = shape
    gen = torch.Generator().manual_seed(0)
    x, weight = torch.randn(n, c, h, w, generator=gen), torch.randn(c, c, 3, 3, generator=gen) * 0.05
    offset, mask = torch.randn(n, 18, h, w, generator=gen), torch.rand(n, 9, h, w, generator=gen)
    plan = kernels._Plan(x, offset, mask, weight, (1, 1), (1, 1), (1, 1))
    table = plan.table(x, parallel=False)[0]
    grad_table = np.zeros_like(table)
    grad_offset, grad_mask = np.empty_like(plan.offset[0]), np.empty_like(plan.mask[0])
    grad_rows = torch.randn(c, plan.l, generator=gen)
    cols = torch.randn(plan.tile, plan.k * plan.c, generator=gen)
    grad_cols = torch.empty_like(cols)
    grad_weight = torch.zeros_like(plan.weight_kc)
    tiles = list(plan.tiles(plan.tile))

    def each_tile(product):
        return lambda: [product(grad_rows[:, lo:hi], hi - lo) for lo, hi in tiles]

    def one_pass():
        for lo, hi in tiles:
            kernels._tile_kernel(table, *plan.geometry(0), lo, hi, plan.limits, plan.one, grad_cols.numpy(),
                                 cols.numpy(), grad_table, True, grad_offset, True, grad_mask, True)

    parts = {"cols oneDNN": each_tile(lambda g, t: matmul(g.t(), plan.weight_kc)),
             "cols mm": each_tile(lambda g, t: torch.mm(g.t(), plan.weight_kc, out=grad_cols[:t])),
             "weight oneDNN": each_tile(lambda g, t: grad_weight.add_(matmul(g, cols[:t]))),
             "weight mm": each_tile(lambda g, t: grad_weight.addmm_(g, cols[:t])),
             "one pass": one_pass}
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        return _round_robin(parts, repeats)
    finally:
        torch.set_num_threads(threads)


def product_schedules(shape: tuple[int, int, int, int], repeats: int) -> dict[str, float]:
    """The forward's product of every tile's columns with the weights (oneDNN's matmul, as the backend
    forms it), median ms of ``repeats`` round-robin rounds, three ways: on one thread; split between
    the backend's two worker threads, one thread each (its parallel schedule); and tile by tile on
    the calling thread with torch's threads (its serial schedule). Each starts 20 ms after the previous
    one, so that torch's spinning OpenMP threads (see the module docstring) have gone to sleep."""
    from eventdc.ops import deform_conv_numba as kernels

    n, c, h, w = shape
    gen = torch.Generator().manual_seed(0)
    x, weight = torch.randn(n, c, h, w, generator=gen), torch.randn(c, c, 3, 3, generator=gen) * 0.05
    plan = kernels._Plan(x, torch.randn(n, 18, h, w, generator=gen), None, weight, (1, 1), (1, 1), (1, 1))
    tiles = [(b, lo, hi) for b in range(n) for lo, hi in plan.tiles(plan.forward_tile)]
    threads = torch.get_num_threads()
    cols = [torch.randn(plan.forward_tile, plan.k * plan.c, generator=gen) for _ in range(threads)]  # one per worker
    out = torch.empty(n, c, plan.l)

    def run(share, worker):
        for b, lo, hi in share:
            kernels.columns_times_weight(cols[worker][:hi - lo], plan.weight_kc, None, out[b, :, lo:hi])

    def one_thread():
        torch.set_num_threads(1)
        try:
            run(tiles, 0)
        finally:
            torch.set_num_threads(threads)

    def workers():
        with kernels._workers.active():
            kernels._workers.run(lambda j: run(tiles[j::threads], j), min(threads, len(tiles)))

    parts = {"one thread": one_thread, "workers": workers, "torch threads": lambda: run(tiles, 0)}
    return _round_robin(parts, repeats, pause_s=0.02)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, default=torch.get_num_threads())
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    # torch's OpenMP threads spin-wait after each parallel op (libgomp: GOMP_SPINCOUNT, OMP_WAIT_POLICY),
    # which changes how fast the numba backend's own threads run right after one: print the setting.
    openmp = ", ".join(f"{name}={os.environ[name]}" for name in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT")
                       if name in os.environ) or "OpenMP wait policy: default"
    print(f"# torch {torch.__version__}, numba {numba.__version__}, {args.threads} threads (torch's and the numba "
          f"backend's), {cpu_name()}, {openmp}")
    bandwidth = copy_bandwidth_gbs()
    print(f"# copy bandwidth (read + write): {bandwidth:.1f} GB/s")
    print("| N,C,H,W | conv fwd ms | tv fwd ms | torch fwd ms | numba fwd ms | tv/conv | torch/conv | numba/conv | "
          "conv bwd ms | tv bwd ms | torch bwd ms | numba bwd ms | tv/conv bwd | torch/conv bwd | numba/conv bwd |")
    print("|---" * 15 + "|")
    conv_ms, numba_bwd_ms = {}, {}
    for shape in SHAPES:
        r = bench_shape(shape, args.repeats)
        conv_ms[shape] = (r["conv_fwd"], r["conv_bwd"])
        numba_bwd_ms[shape] = r["numba_bwd"]
        cells = [",".join(map(str, shape))]
        for phase in ("fwd", "bwd"):
            times = [r[f"{name}_{phase}"] for name in ("conv", "torchvision", "torch", "numba")]
            cells += [f"{t:.1f}" for t in times] + [f"{t / times[0]:.1f}x" for t in times[1:]]
        print("| " + " | ".join(cells) + " |", flush=True)
    print("\n| N,C,H,W | conv FLOP/px | numba fwd B/px | FLOP/B | fwd bytes at bandwidth ms | conv fwd ms | "
          "numba bwd B/px | bwd bytes at bandwidth ms | conv bwd ms |")
    print("|---" * 9 + "|")
    for shape in SHAPES:
        t, pixels = traffic(shape, args.threads), shape[0] * shape[2] * shape[3]
        at_bw = [t[key] * pixels / (bandwidth * 1e9) * 1e3 for key in ("fwd_bytes", "bwd_bytes")]
        print(f"| {','.join(map(str, shape))} | {t['flops']:.0f} | {t['fwd_bytes']:.0f} | "
              f"{t['flops'] / t['fwd_bytes']:.0f} | {at_bw[0]:.1f} | {conv_ms[shape][0]:.1f} | {t['bwd_bytes']:.0f} | "
              f"{at_bw[1]:.1f} | {conv_ms[shape][1]:.1f} |")
    print("\n| N,C,H,W | table ms (numba) | table ms (torch copy_) | copy_/numba | columns ms | product ms (oneDNN) "
          "| GFLOP/s | product ms (torch.mm) | GFLOP/s | mm/oneDNN | product ms (conv form) | GFLOP/s | "
          "conv form/oneDNN | conv fwd ms |")
    print("|---" * 14 + "|")
    for shape in SHAPES:
        r, pixels = forward_parts(shape, args.repeats), shape[0] * shape[2] * shape[3]
        flop = traffic(shape, args.threads)["flops"] * pixels
        print(f"| {','.join(map(str, shape))} | {r['table']:.2f} | {r['torch copy_']:.2f} | "
              f"{r['torch copy_'] / r['table']:.1f}x | {r['columns']:.1f} | {r['product']:.1f} | "
              f"{flop / r['product'] / 1e6:.0f} | {r['matmul']:.1f} | {flop / r['matmul'] / 1e6:.0f} | "
              f"{r['matmul'] / r['product']:.1f}x | {r['conv form']:.1f} | {flop / r['conv form'] / 1e6:.0f} | "
              f"{r['conv form'] / r['product']:.2f}x | {conv_ms[shape][0]:.1f} |")
    print("\n| N,C,H,W | column gradient ms (oneDNN) | GFLOP/s | (torch.mm) | GFLOP/s | mm/oneDNN | weight gradient ms "
          "(oneDNN) | GFLOP/s | (addmm_) | GFLOP/s | addmm_/oneDNN | one pass ms (numba) | the three, one thread ms | "
          f"numba bwd ms ({args.threads} threads) | numba bwd/the three | conv bwd ms |")
    print("|---" * 16 + "|")
    for shape in SHAPES:
        r, pixels = backward_products(shape, args.repeats), shape[2] * shape[3]  # one image
        flop = traffic(shape, args.threads)["flops"] * pixels
        cells = []
        for ours, theirs in (("cols oneDNN", "cols mm"), ("weight oneDNN", "weight mm")):
            cells += [f"{r[ours]:.1f}", f"{flop / r[ours] / 1e6:.0f}", f"{r[theirs]:.1f}",
                      f"{flop / r[theirs] / 1e6:.0f}", f"{r[theirs] / r[ours]:.1f}x"]
        serial = r["cols oneDNN"] + r["weight oneDNN"] + r["one pass"]
        cells += [f"{r['one pass']:.1f}", f"{serial:.1f}", f"{numba_bwd_ms[shape]:.1f}",
                  f"{numba_bwd_ms[shape] / serial:.2f}x", f"{conv_ms[shape][1]:.1f}"]
        print(f"| {','.join(map(str, shape))} | " + " | ".join(cells) + " |", flush=True)
    print(f"\n| N,C,H,W | product ms (one thread) | GFLOP/s | ({args.threads} workers, one thread each) | GFLOP/s | "
          f"(torch's {args.threads} threads, tile by tile) | GFLOP/s | conv fwd ms |")
    print("|---" * 8 + "|")
    for shape in SHAPES:
        r, pixels = product_schedules(shape, args.repeats), shape[0] * shape[2] * shape[3]
        flop = traffic(shape, args.threads)["flops"] * pixels
        cells = [f"{r[name]:.1f} | {flop / r[name] / 1e6:.0f}" for name in ("one thread", "workers", "torch threads")]
        print(f"| {','.join(map(str, shape))} | " + " | ".join(cells) + f" | {conv_ms[shape][0]:.1f} |", flush=True)


if __name__ == "__main__":
    main()
