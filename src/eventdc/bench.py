"""``eventdc bench latency``: parameters, MACs, median latency and peak memory of models.

- MACs are counted by ``torch.utils.flop_counter.FlopCounterMode`` on one forward pass and reported
  as FLOPs / 2. It counts convolutions (transposed included) and matrix products; element-wise ops,
  normalisation, interpolation and ``grid_sample`` are not counted, and non-learned (numpy/OpenCV)
  methods report 0.
- Latency is the median over ``--runs`` forward passes after ``--warmup`` untimed ones, batch 1 by
  default, on inputs of the requested size (random RGB, 5 % sparse depth, sparse events). On CUDA it
  is measured with CUDA events and synchronisation.
- Peak memory: on CUDA ``torch.cuda.max_memory_allocated`` above the model's own memory; on CPU the
  peak resident set reached during the warm-up and timed passes minus the resident set just before
  them. A peak is only meaningful in a fresh process, so each row runs in its own process (an ONNX
  file is exported in yet another one); ``--no-isolate`` runs in-process and reports no CPU memory.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

import torch
from torch import nn

from eventdc.errors import EventDCError
from eventdc.runtime.batch import synthetic_batch


def parse_size(text: str) -> tuple[int, int]:
    """``"320x256"`` -> (width, height); a bad size is an EventDCError."""
    from eventdc.checks import size_wxh

    try:
        return size_wxh(text)
    except argparse.ArgumentTypeError as exc:
        raise EventDCError(str(exc)) from None


def count_macs(model: nn.Module, batch: dict) -> int:
    from torch.utils.flop_counter import FlopCounterMode

    counter = FlopCounterMode(display=False)
    with torch.no_grad(), counter:
        model(batch)
    return counter.get_total_flops() // 2


def _peak_rss_mib() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux reports KiB


def _rss_mib() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def _time_cuda(fn, runs: int, warmup: int) -> float:
    for _ in range(warmup):
        fn()
    torch.cuda.synchronize()
    times = []
    for _ in range(runs):
        start, end = torch.cuda.Event(enable_timing=True), torch.cuda.Event(enable_timing=True)
        start.record()
        fn()
        end.record()
        torch.cuda.synchronize()
        times.append(start.elapsed_time(end))
    return statistics.median(times)


def export_for_bench(model_name: str, width: int, height: int, path: str | Path, batch: int = 1,
                     event_channels: int = 5, imports: tuple[str, ...] = ()) -> None:
    """The ONNX file ``measure(backend="onnx")`` times (exported apart, so tracing is not measured)."""
    from eventdc.checkpoint import import_modules
    from eventdc.models import build_model
    from eventdc.runtime.onnx import model_to_onnx

    import_modules(list(imports))
    torch.manual_seed(0)
    model_to_onnx(build_model(model_name).eval(), synthetic_batch(width, height, event_channels, batch), path)


def measure(model_name: str, width: int, height: int, *, dcn_backend: str | None = None, **options) -> dict:
    """One row of the table: params, MACs, median latency (ms) and peak memory (MiB, or None).

    ``dcn_backend``: the deformable-conv kernel of the torch backend (``eventdc.ops``' default if
    None), restored afterwards. ``options``: those of :func:`_measure`.
    """
    from eventdc.ops import get_default_backend, set_default_backend

    previous = get_default_backend()
    set_default_backend(dcn_backend or previous)
    try:
        return _measure(model_name, width, height, **options)
    finally:
        set_default_backend(previous)


def _measure(model_name: str, width: int, height: int, *, backend: str = "torch", runs: int = 20,
             warmup: int = 5, device: str = "cpu", threads: int = 0, batch: int = 1, event_channels: int = 5,
             imports: tuple[str, ...] = (), isolated: bool = False, onnx_path: str | Path | None = None) -> dict:
    """The timed passes come first, so that the peak resident set they reach is not masked by the
    extra forward that counts MACs. ``onnx_path`` (backend onnx): a file from ``export_for_bench``."""
    from eventdc.checkpoint import import_modules
    from eventdc.models import build_model
    from eventdc.ops import get_default_backend
    from eventdc.runtime.device import median_latency_ms
    from eventdc.runtime.onnx import ort_feeds, ort_session

    import_modules(list(imports))
    if threads:
        torch.set_num_threads(threads)
    if backend not in ("torch", "onnx"):
        raise EventDCError(f"unknown backend {backend!r} (torch, onnx)")
    inputs = synthetic_batch(width, height, event_channels, batch)
    row = {"model": model_name, "size": f"{width}x{height}", "backend": backend, "device": device,
           "batch": batch, "threads": torch.get_num_threads(),
           "dcn_backend": get_default_backend() if backend == "torch" else None}
    if backend == "onnx":
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            if onnx_path is None:
                onnx_path = Path(tmp) / "model.onnx"
                export_for_bench(model_name, width, height, onnx_path, batch, event_channels, imports)
            rss0 = _rss_mib()
            session = ort_session(onnx_path, threads)
            feeds = ort_feeds(session, inputs)
            row["latency_ms"] = median_latency_ms(lambda: session.run(None, feeds), runs, warmup)
            row["peak_mem_mib"] = _peak_rss_mib() - rss0 if isolated else None
            del session
    torch.manual_seed(0)
    model = build_model(model_name).eval()
    if backend == "torch":
        dev = torch.device(device)
        model.to(dev)
        dev_inputs = {k: v.to(dev) for k, v in inputs.items()}

        def forward():
            with torch.no_grad():
                model(dev_inputs)

        if dev.type == "cuda":
            torch.cuda.reset_peak_memory_stats(dev)
            base = torch.cuda.memory_allocated(dev)
            row["latency_ms"] = _time_cuda(forward, runs, warmup)
            row["peak_mem_mib"] = (torch.cuda.max_memory_allocated(dev) - base) / 2**20
        else:
            rss0 = _rss_mib()
            row["latency_ms"] = median_latency_ms(forward, runs, warmup)
            row["peak_mem_mib"] = _peak_rss_mib() - rss0 if isolated else None
    row["params"] = sum(p.numel() for p in model.parameters())
    row["macs"] = count_macs(model.cpu(), inputs)
    return row


def run_all(models: list[str], sizes: list[tuple[int, int]], backends: list[str], isolate: bool = True,
            progress: bool = True, **options) -> list[dict]:
    """Every model x size x backend, each in a fresh process when ``isolate``."""
    from tqdm import tqdm

    jobs = [(m, w, h, b) for m in models for (w, h) in sizes for b in backends]
    rows = []
    if isolate:
        import multiprocessing
        import tempfile
        from concurrent.futures import ProcessPoolExecutor

        ctx = multiprocessing.get_context("spawn")
        export_opts = {k: options[k] for k in ("batch", "event_channels", "imports") if k in options}
        with tempfile.TemporaryDirectory() as tmp, \
                ProcessPoolExecutor(1, mp_context=ctx, max_tasks_per_child=1) as pool:
            for m, w, h, b in tqdm(jobs, desc="bench", disable=not progress):
                path = None
                if b == "onnx":  # exported in its own process too, so its peak memory is not counted
                    path = Path(tmp) / f"{m}_{w}x{h}.onnx"
                    pool.submit(export_for_bench, m, w, h, path, **export_opts).result()
                rows.append(pool.submit(measure, m, w, h, backend=b, isolated=True, onnx_path=path,
                                        **options).result())
    else:
        for m, w, h, b in tqdm(jobs, desc="bench", disable=not progress):
            rows.append(measure(m, w, h, backend=b, **options))
    return rows


def format_table(rows: list[dict]) -> str:
    """The rows as a markdown table; a deformable-conv kernel other than the default is named."""
    from eventdc.ops import DEFAULT_BACKEND

    ref = rows[0]["latency_ms"] if rows else 1.0
    lines = ["| model | size (WxH) | backend | params (M) | MACs (G) | median latency (ms) | FPS | "
             "× first row | peak memory (MiB) |", "|" + "---|" * 9]
    for r in rows:
        mem = "n/a" if r["peak_mem_mib"] is None else f"{r['peak_mem_mib']:.0f}"
        backend = r["backend"] + (f" ({r['dcn_backend']} DCN)" if r.get("dcn_backend") not in (None, DEFAULT_BACKEND)
                                  else "")
        lines.append(f"| {r['model']} | {r['size']} | {backend} | {r['params'] / 1e6:.2f} | "
                     f"{r['macs'] / 1e9:.2f} | {r['latency_ms']:.1f} | {1000.0 / r['latency_ms']:.1f} | "
                     f"{r['latency_ms'] / ref:.2f} | {mem} |")
    return "\n".join(lines)


def _cmd_latency(args) -> int:
    from eventdc.runtime.device import resolve_device

    if args.json:
        from eventdc.io import check_output

        check_output(args.json, "--json", suffixes=(".json",))
    device = str(resolve_device(args.device))
    if device.startswith("cuda") and args.backend != "torch":
        raise EventDCError("--backend onnx times onnxruntime on CPU; use --device cpu")
    backends = ["torch", "onnx"] if args.backend == "both" else [args.backend]
    sizes = list(args.size)
    options = dict(runs=args.runs, warmup=args.warmup, device=device, threads=args.threads, batch=args.batch,
                   event_channels=args.event_channels, imports=tuple(args.imports), dcn_backend=args.dcn_backend)
    # CUDA measures its own peak memory; a fresh process per row is needed only for CPU memory.
    rows = run_all(args.model, sizes, backends, isolate=not args.no_isolate and device == "cpu", **options)
    cpu = os.cpu_count()
    print(f"device: {device}" + (f" ({torch.cuda.get_device_name(device)})" if device.startswith("cuda") else
                                 f", {rows[0]['threads']} torch threads of {cpu} cores")
          + f"; batch {args.batch}; median of {args.runs} runs after {args.warmup} warm-up")
    print(format_table(rows))
    print("MACs = FLOPs / 2 from torch.utils.flop_counter (convolutions and matrix products only).")
    if args.json:
        from eventdc.io import write_text

        write_text(args.json, json.dumps({"date": time.strftime("%Y-%m-%d"), "rows": rows}, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


def add_parser(subparsers) -> None:
    from eventdc.checks import nonneg_int, positive_int, size_wxh

    p = subparsers.add_parser("bench")
    sub = p.add_subparsers(dest="bench_command", required=True, metavar="SUBCOMMAND")
    lat = sub.add_parser("latency", help="median latency after warm-up, params, MACs, peak memory",
                         description="Median latency (ms) after warm-up, parameters, MACs and peak memory "
                                     "(MiB) of models, one row per model, size and backend.",
                         formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    lat.add_argument("--model", nargs="+", required=True, help="registered model name(s)")
    lat.add_argument("--size", nargs="+", type=size_wxh, default=[(320, 256)],
                     help="input WIDTHxHEIGHT in pixels, one or more")
    lat.add_argument("--runs", type=positive_int, default=20, help="timed forward passes")
    lat.add_argument("--warmup", type=nonneg_int, default=5, help="untimed forward passes first")
    lat.add_argument("--batch", type=positive_int, default=1, help="batch size")
    lat.add_argument("--device", default="cpu", help="cpu, cuda or auto")
    lat.add_argument("--threads", type=nonneg_int, default=0, help="torch/onnxruntime threads (0 = default)")
    lat.add_argument("--backend", default="torch", choices=["torch", "onnx", "both"],
                     help="time PyTorch, onnxruntime (CPU) or both")
    lat.add_argument("--dcn-backend", choices=["torch", "numba", "torchvision"],
                     help="deformable-conv kernel for --backend torch (default: eventdc.ops' default, numba)")
    lat.add_argument("--event-channels", type=positive_int, default=5, help="event tensor channels (5 = voxel grid)")
    lat.add_argument("--imports", nargs="*", default=[], help="modules that register extra models")
    lat.add_argument("--json", help="write the rows here (.json)")
    lat.add_argument("--no-isolate", action="store_true", help="measure in this process (no CPU memory)")
    lat.set_defaults(func=_cmd_latency)
