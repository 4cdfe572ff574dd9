"""The numba deform-conv forward's two schedules, right after a parallel torch op and not.

Run: ``.venv/bin/python benchmarks/deform_conv_schedules.py [--rounds 12] [--threads N]``

Per shape of ``benchmarks/deform_conv.py`` (no grad, 3x3, C->C, mask), the median time of:
- ``F.conv2d`` (the reference);
- the numba forward with worker threads and on the calling thread (``SERIAL_COLUMN_VALUES``
  forced either way), each timed right after an ``F.conv2d`` (torch's OpenMP threads are then
  still spin-waiting, as inside a model) and right after another numba call (they are not);
- which schedule the backend picks at this thread count.
Rounds interleave every variant, in one process on the same tensors. Run it once with
``GOMP_SPINCOUNT=10000`` in the environment to see how much of the gap is torch's spinning.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import torch
import torch.nn.functional as F

import eventdc.ops.deform_conv_numba as numba_path
from eventdc.ops import deform_conv2d

SHAPES = [(1, 64, 64, 192), (1, 128, 32, 96), (1, 64, 128, 384), (1, 32, 256, 512)]
SCHEDULES = {"workers": 0, "calling thread": 1 << 62}  # SERIAL_COLUMN_VALUES forcing each


def _ms(fn) -> float:
    start = time.perf_counter()
    fn()
    return (time.perf_counter() - start) * 1e3


def bench_shape(shape: tuple[int, int, int, int], rounds: int) -> dict[str, float]:
    n, c, h, w = shape
    gen = torch.Generator().manual_seed(0)
    x, weight = torch.randn(n, c, h, w, generator=gen), torch.randn(c, c, 3, 3, generator=gen) * 0.05
    offset, mask = torch.randn(n, 18, h, w, generator=gen), torch.rand(n, 9, h, w, generator=gen)

    def conv():
        F.conv2d(x, weight, padding=1)

    def dcn():
        deform_conv2d(x, offset, weight, padding=1, mask=mask, backend="numba")

    samples: dict[str, list[float]] = {}
    default = numba_path.SERIAL_COLUMN_VALUES
    try:
        with torch.no_grad():
            for round_index in range(rounds + 1):  # round 0 warms up (and compiles)
                times = {"conv": _ms(conv)}
                for name, threshold in SCHEDULES.items():
                    numba_path.SERIAL_COLUMN_VALUES = threshold
                    conv()
                    times[f"{name}, after a conv"] = _ms(dcn)
                    times[f"{name}, after numba"] = _ms(dcn)
                if round_index:
                    for key, value in times.items():
                        samples.setdefault(key, []).append(value)
    finally:
        numba_path.SERIAL_COLUMN_VALUES = default
    return {key: statistics.median(values) for key, values in samples.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rounds", type=int, default=12)
    parser.add_argument("--threads", type=int, default=torch.get_num_threads())
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    spin = os.environ.get("GOMP_SPINCOUNT", "default")
    print(f"# torch {torch.__version__}, {args.threads} threads, GOMP_SPINCOUNT={spin}; "
          f"median of {args.rounds} interleaved rounds, ms")
    columns = ["conv"] + [f"{s}, {when}" for s in SCHEDULES for when in ("after a conv", "after numba")]
    print("| N,C,H,W | " + " | ".join(columns) + " | backend picks |")
    print("|---" * (len(columns) + 2) + "|")
    for shape in SHAPES:
        result = bench_shape(shape, args.rounds)
        x, offset = torch.empty(shape), torch.empty(shape[0], 18, *shape[2:])
        plan = numba_path._Plan(x, offset, None, torch.empty(shape[1], shape[1], 3, 3), (1, 1), (1, 1), (1, 1))
        picked = "calling thread" if plan.serial_forward(args.threads) else "workers"
        print(f"| {','.join(map(str, shape))} | " + " | ".join(f"{result[k]:.1f}" for k in columns)
              + f" | {picked} |", flush=True)


if __name__ == "__main__":
    main()
