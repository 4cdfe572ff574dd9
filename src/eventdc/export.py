"""``eventdc export``: a checkpoint as ONNX, checked against PyTorch in onnxruntime.

The graph takes ``rgb`` (B×3×H×W in [0, 1]), ``sparse`` (B×1×H×W, m) and ``events`` (B×C×H×W, the
checkpoint's representation) and returns ``pred`` (B×1×H×W, m). H and W are those of the sample
padded to a multiple of 32 (or dynamic with ``--dynamic``). The model spec, the representation and
the event window are stored in the ONNX metadata. The file is installed only if the parity check
passes (max |ORT − torch| ≤ ``--tolerance`` m on a real sample). The tracing itself is
:func:`eventdc.runtime.onnx.model_to_onnx`.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

from eventdc.errors import EventDCError
from eventdc.runtime.batch import as_batch, check_inputs, event_channels_of, pad_inputs, predict
from eventdc.runtime.device import median_latency_ms
from eventdc.runtime.onnx import DEFAULT_OPSET, INPUTS, MIN_OPSET, model_to_onnx, ort_feeds, ort_session


def export_onnx(checkpoint: str | os.PathLike, out: str | os.PathLike, sample: dict | None = None,
                check_parity: bool = True, *, data: str | os.PathLike | None = None, split: str = "val",
                opset: int = DEFAULT_OPSET, dynamic: bool = False, tolerance: float = 1e-3, use_ema: bool = True,
                runs: int = 0, warmup: int = 3, threads: int = 0) -> dict:
    """Export ``checkpoint`` (a file or shipped weights' name) to the ONNX file ``out``.

    ``sample``: the batch of one (``rgb``, ``sparse``, ``events``[, ``K``], any H x W) it is traced
    on and checked with; default: the first sample of ``split`` of ``data`` (default: the
    checkpoint's ``data.root``). ``check_parity``: ``out`` is written only if onnxruntime's
    prediction is within ``tolerance`` m of PyTorch's (else an EventDCError, nothing written).
    ``runs`` > 0: also the median CPU latency of both over ``runs`` calls after ``warmup``.
    Returns ``{path, opset, size_hw, dynamic, sample, max_diff_m, ort_ms, torch_ms}`` (None where
    not measured)."""
    from eventdc.checkpoint import load_checkpoint, model_from_checkpoint
    from eventdc.pretrained import resolve_checkpoint

    out = Path(out)
    state = load_checkpoint(resolve_checkpoint(checkpoint))
    model = model_from_checkpoint(state, use_ema=use_ema)
    cfg = state["config"]
    name = "the given sample"
    if sample is None:
        from eventdc.runtime.data import build_eval_dataset

        data = data or cfg["data"]["root"]
        dataset = build_eval_dataset(str(data), split, cfg["data"])
        sample = as_batch(dataset[0])
        name = dataset.samples[0].key if hasattr(dataset, "samples") else "sample 0"
    check_inputs(sample, event_channels_of(state), data)
    multiple = int(getattr(model, "size_multiple", 32))
    padded = pad_inputs({k: sample[k] for k in INPUTS if k in sample}, multiple)
    metadata = {"eventdc_model_spec": state["model_spec"], "representation": cfg["data"]["representation"],
                "event_window_us": state.get("event_window_us"), "size_multiple": multiple,
                "export_size_hw": list(padded["rgb"].shape[-2:]), "checkpoint_step": state.get("step")}
    report = {"path": out, "opset": opset, "size_hw": tuple(padded["rgb"].shape[-2:]), "dynamic": dynamic,
              "sample": name, "max_diff_m": None, "ort_ms": None, "torch_ms": None}
    staging = out.with_name(f".{out.name}.unchecked") if check_parity else out
    model_to_onnx(model, padded, staging, opset, dynamic, metadata)
    try:
        session = ort_session(staging, threads)
        feeds = ort_feeds(session, padded)
        if check_parity:
            H, W = sample["rgb"].shape[-2:]
            ort_pred = session.run(["pred"], feeds)[0][..., :H, :W]
            diff = report["max_diff_m"] = float(np.abs(ort_pred - predict(model, sample).numpy()).max())
            if not diff <= tolerance:
                raise EventDCError(f"parity check failed: max |onnxruntime - torch| = {diff:.3g} m > "
                                   f"{tolerance:g} m (file not written)", out)
        if runs > 0:
            report["ort_ms"] = median_latency_ms(lambda: session.run(["pred"], feeds), runs, warmup)
            report["torch_ms"] = median_latency_ms(lambda: predict(model, sample), runs, warmup)
        if check_parity:
            staging.replace(out)
    finally:
        if check_parity:
            staging.unlink(missing_ok=True)
    return report


def _cmd_export(args) -> int:
    from eventdc.io import check_output

    if args.format != "onnx":
        raise EventDCError(f"unknown format {args.format!r} (supported: onnx)")
    out = check_output(args.out, "--out", suffixes=(".onnx",), inputs={"--checkpoint": args.checkpoint},
                       datasets={"--data": args.data}, force=args.force)
    r = export_onnx(args.checkpoint, out, data=args.data, split=args.split, opset=args.opset, dynamic=args.dynamic,
                    tolerance=args.tolerance, use_ema=not args.no_ema, runs=args.runs, warmup=args.warmup,
                    threads=args.threads)
    (Hp, Wp), ort_ms, torch_ms = r["size_hw"], r["ort_ms"], r["torch_ms"]
    print(f"wrote {out} (opset {args.opset}, {Wp}x{Hp}{', dynamic H/W' if args.dynamic else ''})")
    print(f"parity on {r['sample']}: max |ORT - torch| = {r['max_diff_m']:.2e} m (tolerance {args.tolerance:g} m)")
    print(f"CPU latency at {Wp}x{Hp}, median of {args.runs} after {args.warmup} warm-up: "
          f"onnxruntime {ort_ms:.1f} ms, torch {torch_ms:.1f} ms ({torch_ms / ort_ms:.2f}x)")
    return 0


def add_parser(subparsers) -> None:
    from eventdc.checks import nonneg_float, nonneg_int, number, positive_int

    p = subparsers.add_parser("export", formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--checkpoint", required=True, help="a checkpoint file, or the name of shipped weights "
                                                      "(`eventdc pretrained list`)")
    p.add_argument("--format", default="onnx", help="onnx (the only one; --out must end in .onnx)")
    p.add_argument("--out", required=True, help="the .onnx file to write (only if the parity check passes)")
    p.add_argument("--data", help="dataset for the parity sample (default: the checkpoint's data.root)")
    p.add_argument("--split", default="val", help="split of --data the parity sample comes from")
    p.add_argument("--opset", type=number(int, MIN_OPSET), default=DEFAULT_OPSET,
                   help=f"ONNX opset, {MIN_OPSET} or newer (from 19 deformable convs are ONNX's DeformConv; "
                        f"default {DEFAULT_OPSET})")
    p.add_argument("--dynamic", action="store_true", help="dynamic batch, height and width axes")
    p.add_argument("--tolerance", type=nonneg_float, default=1e-3, help="parity tolerance in metres")
    p.add_argument("--runs", type=positive_int, default=20, help="timed runs of the latency comparison")
    p.add_argument("--warmup", type=nonneg_int, default=3, help="untimed runs before them")
    p.add_argument("--threads", type=nonneg_int, default=0, help="onnxruntime intra-op threads (0 = default)")
    p.add_argument("--no-ema", action="store_true", help="export the raw weights even if EMA weights exist")
    p.add_argument("--force", action="store_true", help="overwrite --out even if it is a checkpoint")
    p.set_defaults(func=_cmd_export)
