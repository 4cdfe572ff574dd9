"""What eventdc-tiny's full-resolution residual head costs (docs/model.md), side by side in one process.

    python benchmarks/tiny_head_cost.py [--size 320x256] [--rounds 20] [--threads 2] [--profile]

Times, round-robin in one process, ONNX Runtime and PyTorch eager (batch 1, synthetic input):
cpu-bench v1's eventdc-tiny (the paper's head at 1/4 resolution, ``TINY_V1``), today's eventdc-tiny (design
round 17's), today's without the mean event time (round 5's), without the deskew and the viewing rays too
(design round 3's), without the motion fill too (cpu-bench v2 before design round 3), today's with fewer
propagation steps, and today's with design rounds 9, 10, 13, 15, 16 and 18's additions (a deeper head, the depth
integration in 10 and in 4 steps, the deskew's velocity from layers of its own, the event correlation feature,
the velocity pooling) and design rounds 19 to 22's (EMA at the two deepest encoder stages only, no EMA, EMA
aligning the depth only, the first with 4 integration steps, EMA from stage 1); and what three fast paths
buy: today's exported at opset 17 (deformable convs as GridSample + MatMul instead of ONNX's
DeformConv), today's in eager with the pure-PyTorch propagation instead of the numba kernel, and today's in
eager with its weights (and so its activations) in NCHW instead of channels-last.
Prints the median per model (over rounds x 3 timed calls), its ratio to v1's (whose eager row is
untouched by every fast path, its weights kept in NCHW: a yardstick of the machine's speed at that
moment) and to today's eventdc-tiny's.
Run it on a machine with nothing else running.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

V1 = "v1 (paper head at 1/4)"
NO_EVENT_TIME = {"guide_event_time": False}
NO_DESKEW = {**NO_EVENT_TIME, "deskew_max_px": 0, "guide_rays": False}
VARIANTS = {"eventdc-tiny": {}, "without the mean event time (round 5)": NO_EVENT_TIME,
            "without the deskew and rays (round 3)": NO_DESKEW,
            "without the motion fill (v2)": {**NO_DESKEW, "motion_fill": 0},
            "residual, 6 propagation steps": {"propagation_steps": 6},
            "residual, no propagation": {"propagation_steps": 0},
            # design rounds 9, 10, 13, 15, 16 and 18's candidates (BENCHMARKS.md, "Design rounds 6 to 13", "14 and 15",
            # "16 and 17", "18")
            "with a deeper head (round 9)": {"residual_blocks": 1},
            "with the depth integration (round 10)": {"integration_steps": 10},
            "with 4 integration steps (round 13)": {"integration_steps": 4},
            "with the velocity branch (round 15)": {"velocity_branch": True},
            "with the event correlation (round 16)": {"event_correlation": 4},
            "with the velocity pooling (round 18)": {"velocity_pooling": 15},
            # design round 19's candidates, for the eager target: EMA at the two deepest stages only, and none
            "with EMA from stage 2 (round 19)": {"ema_first_stage": 2},
            "without EMA (round 19)": {"ema": False},
            # design round 20's: EMA aligning the depth feature only
            "with EMA aligning the depth only (round 20)": {"ema_align_rgb": False},
            # design round 21's: round 19's first and round 13's together
            "with EMA from stage 2 and 4 integration steps (round 21)": {"ema_first_stage": 2, "integration_steps": 4},
            # design round 22's: EMA from stage 1 (none at 1/4 resolution)
            "with EMA from stage 1 (round 22)": {"ema_first_stage": 1}}  # and V1: eventdc.models.eventdc.TINY_V1
OPSET_17 = "eventdc-tiny, DCNs as GridSample (opset 17)"  # ONNX Runtime only
TORCH_PROPAGATION = "eventdc-tiny, propagation in PyTorch (no numba)"  # eager only
NCHW = "eventdc-tiny, NCHW weights (not channels-last)"  # eager only


BLOCK = 4


def main(argv: list[str] | None = None) -> None:
    from eventdc.bench import parse_size
    from eventdc.runtime.batch import synthetic_batch
    from eventdc.runtime.device import cpu_name
    from eventdc.runtime.onnx import model_to_onnx, ort_feeds, ort_session
    from eventdc.models import build_model
    from eventdc.models.eventdc import TINY_V1
    from eventdc.ops.dispatch import without_numba

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--size", default="320x256", help="WIDTHxHEIGHT")
    p.add_argument("--rounds", type=int, default=7, help=f"rounds of {BLOCK} calls per model")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--profile", action="store_true", help="also print ONNX Runtime's and PyTorch eager's time per "
                   "operator type for eventdc-tiny (10 calls each)")
    args = p.parse_args(argv)
    width, height = parse_size(args.size)
    torch.set_num_threads(args.threads)
    x = synthetic_batch(width, height)  # with K and each point's instant, which the deskew reads
    runners, params, files = {}, {}, {}
    tmp = Path(tempfile.mkdtemp())
    eager_only = (TORCH_PROPAGATION, NCHW)
    models = {V1: {**TINY_V1, **NO_DESKEW}, **VARIANTS, OPSET_17: {}, **dict.fromkeys(eager_only, {})}
    for name, overrides in models.items():
        model = build_model("eventdc-tiny", **overrides).eval()
        if name in (NCHW, V1):  # (v1 as timed before EventDC's weights became channels-last)
            model.to(memory_format=torch.contiguous_format)
        params[name] = sum(p.numel() for p in model.parameters())
        if name not in eager_only:
            path = files[name] = tmp / f"{len(files)}.onnx"
            model_to_onnx(model, x, path, **({"opset": 17} if name == OPSET_17 else {}))
            session = ort_session(path, threads=args.threads)
            feeds = ort_feeds(session, x)
            runners[f"{name} | ONNX Runtime"] = lambda s=session, f=feeds: s.run(None, f)
        if name == OPSET_17:
            continue

        def eager(m=model, fallback=name == TORCH_PROPAGATION):
            with torch.no_grad(), without_numba("propagation_numba") if fallback else contextlib.nullcontext():
                m(x)
        runners[f"{name} | torch"] = eager
    for run in runners.values():  # warm-up
        run()
        run()
    times = {k: [] for k in runners}
    # Each ONNX Runtime session and torch have their own thread pools, which spin-wait after a call;
    # a pool still spinning slows the next model's call. So every round runs each model in a block of
    # BLOCK calls and keeps all but the first (a deployed model runs alone, back to back).
    for _ in range(args.rounds):
        for k, run in runners.items():
            for i in range(BLOCK):
                t = time.perf_counter()
                run()
                if i:
                    times[k].append(time.perf_counter() - t)
    print(f"`python benchmarks/tiny_head_cost.py --size {args.size} --rounds {args.rounds} --threads {args.threads}`, "
          f"{cpu_name()}, {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC")
    print("\n| model | backend | params (M) | median latency (ms) | × v1 (same backend) | × eventdc-tiny (same backend) |"
          "\n|---|---|---|---|---|---|")
    for k, t in times.items():
        name, backend = k.split(" | ")
        base, tiny = np.median(times[f"{V1} | {backend}"]), np.median(times[f"eventdc-tiny | {backend}"])
        print(f"| {name} | {backend} | {params[name] / 1e6:.2f} | {np.median(t) * 1000:.1f} | {np.median(t) / base:.2f} | "
              f"{np.median(t) / tiny:.2f} |")


    if args.profile:
        profile(files["eventdc-tiny"], x, args.threads)
        profile_eager(build_model("eventdc-tiny").eval(), x)


def profile(path: Path, x: dict, threads: int, calls: int = 10) -> None:
    """ONNX Runtime's own profile of ``path``: milliseconds per call by operator type."""
    import collections
    import json

    import onnxruntime as ort

    from eventdc.runtime.onnx import ort_feeds

    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.enable_profiling = True
    options.profile_file_prefix = str(path.with_suffix(""))
    session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
    feeds = ort_feeds(session, x)
    for _ in range(calls):
        session.run(None, feeds)
    per_op, nodes = collections.Counter(), collections.Counter()
    for event in json.loads(Path(session.end_profiling()).read_text()):
        if event.get("cat") == "Node" and event["name"].endswith("_kernel_time"):
            per_op[event["args"]["op_name"]] += event["dur"]
            nodes[event["args"]["op_name"]] += 1
    print("\n| operator (eventdc-tiny, ONNX Runtime) | ms per call | nodes |\n|---|---|---|")
    for op, us in per_op.most_common(12):
        print(f"| {op} | {us / calls / 1000:.2f} | {nodes[op] // calls} |")


def profile_eager(model: torch.nn.Module, x: dict, calls: int = 10) -> None:
    """torch.profiler's self time of ``model``'s eager forward: milliseconds per call by operator. Self times
    leave out the Python between operators, so their sum can fall short of the median above."""
    from torch.profiler import ProfilerActivity
    from torch.profiler import profile as torch_profile

    with torch.no_grad():
        model(x)
        with torch_profile(activities=[ProfilerActivity.CPU]) as prof:
            for _ in range(calls):
                model(x)
    events = sorted(prof.key_averages(), key=lambda e: -e.self_cpu_time_total)
    total = sum(e.self_cpu_time_total for e in events)
    print("\n| operator (eventdc-tiny, PyTorch eager) | ms per call | calls per forward |\n|---|---|---|")
    for e in events[:12]:
        print(f"| {e.key} | {e.self_cpu_time_total / calls / 1000:.2f} | {e.count // calls} |")
    print(f"| all operators | {total / calls / 1000:.2f} | - |")


if __name__ == "__main__":
    main()
