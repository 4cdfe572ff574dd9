"""Where and how a model runs: the device, batches moved there, thread counts, latency."""

from __future__ import annotations

import os
import platform
import statistics
import time
from pathlib import Path
from typing import Callable

import torch

from eventdc.errors import EventDCError


def resolve_device(name: str = "auto", local_rank: int = 0) -> torch.device:
    """``auto`` (CUDA if available, else CPU), ``cpu``, ``cuda`` (this process's GPU) or ``cuda:N``."""
    if name == "auto":
        name = f"cuda:{local_rank}" if torch.cuda.is_available() else "cpu"
    elif name == "cuda":
        name = f"cuda:{local_rank}"
    try:
        device = torch.device(name)
    except RuntimeError:
        raise EventDCError(f"unknown device {name!r} (cpu, cuda, cuda:N or auto)") from None
    if device.type == "cuda" and not torch.cuda.is_available():
        raise EventDCError(f"device {name!r} requested but CUDA is not available")
    return device


def to_device(batch: dict, device: torch.device) -> dict:
    """The batch with its tensors on ``device`` (other entries, e.g. ``meta``, as they are)."""
    return {k: (v.to(device, non_blocking=True) if torch.is_tensor(v) else v) for k, v in batch.items()}


def set_threads(n: int) -> None:
    """Threads for torch and for numba (event representations, deformable convs); ``n`` <= 0 leaves
    both as they are."""
    import numba

    if n > 0:
        torch.set_num_threads(n)
        numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))


def cpu_name(cpuinfo: str | Path = "/proc/cpuinfo") -> str:
    """The CPU for a benchmark's header, e.g. "AMD EPYC (x86_64, 2 cores)": timings and even their
    ratios differ between machines of one architecture (MKL's sgemm, for one, runs far below oneDNN's
    convolutions on some AMD CPUs), and a VM's model can change between runs of the same command."""
    try:
        lines = Path(cpuinfo).read_text(errors="replace").splitlines()
    except OSError:
        lines = []
    names = [line.split(":", 1)[1].strip() for line in lines if line.startswith("model name") and ":" in line]
    name = names[0] if names and names[0] else (platform.processor() or "CPU")
    return f"{name} ({platform.machine()}, {os.cpu_count()} cores)"


def median_latency_ms(fn: Callable[[], object], runs: int = 20, warmup: int = 3) -> float:
    """Median wall time of ``fn()`` over ``runs`` calls, after ``warmup`` untimed ones."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(runs):
        tic = time.perf_counter()
        fn()
        times.append((time.perf_counter() - tic) * 1000.0)
    return statistics.median(times)
