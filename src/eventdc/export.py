"""``eventdc export``: a checkpoint as ONNX, checked against PyTorch in onnxruntime.

The graph takes ``rgb`` (B×3×H×W in [0, 1]), ``sparse`` (B×1×H×W, m) and ``events`` (B×C×H×W, the
checkpoint's representation) and returns ``pred`` (B×1×H×W, m). H and W are those of the sample
padded to a multiple of 32 (or dynamic with ``--dynamic``). The model spec, the representation and
the event window are stored in the ONNX metadata. The file is installed only if the parity check
passes (max |ORT − torch| ≤ ``--tolerance`` m on a real sample).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
import warnings
from pathlib import Path

import numpy as np
import torch
from torch import nn

from eventdc.errors import EventDCError

INPUTS = ("rgb", "sparse", "events", "K")


class _Positional(nn.Module):
    """The dict-in, dict-out model as ``(rgb, sparse, events[, K]) -> pred`` for the exporter."""

    def __init__(self, model: nn.Module, names: tuple[str, ...]):
        super().__init__()
        self.model, self.names = model, names

    def forward(self, *tensors):
        return self.model(dict(zip(self.names, tensors)))["pred"]


def export_onnx(model: nn.Module, batch: dict, path: str | Path, opset: int = 17, dynamic: bool = False,
                metadata: dict | None = None) -> None:
    """Export ``model`` traced on ``batch`` (already padded to the model's multiple) to ``path``."""
    import onnx

    from eventdc.io import atomic_path

    if opset < 17:
        raise EventDCError(f"opset {opset} is too old: use 17 or newer")
    names = tuple(n for n in INPUTS if n in batch)
    args = tuple(batch[n] for n in names)
    axes = {n: {0: "batch", 2: "height", 3: "width"} for n in names if n != "K"} if dynamic else None
    if dynamic:
        axes["pred"] = {0: "batch", 2: "height", 3: "width"}
    with atomic_path(path) as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the TorchScript exporter's deprecation and tracer notes
        try:
            # The wrapper must be in eval mode too: the exporter restores the wrapper's mode
            # afterwards, recursively, which would leave the model training (BatchNorm updating).
            torch.onnx.export(_Positional(model, names).eval(), args, str(tmp), dynamo=False,
                              opset_version=opset, input_names=list(names), output_names=["pred"],
                              dynamic_axes=axes, do_constant_folding=True)
        except Exception as exc:
            raise EventDCError(f"ONNX export failed: {str(exc).splitlines()[0][:300]}", path) from None
        finally:
            model.eval()
        proto = onnx.load(str(tmp))
        onnx.checker.check_model(proto)
        if metadata:
            onnx.helper.set_model_props(proto, {k: json.dumps(v) for k, v in metadata.items()})
            onnx.save(proto, str(tmp))


def ort_session(path: str | Path, threads: int = 0):
    import onnxruntime as ort

    options = ort.SessionOptions()
    if threads:
        options.intra_op_num_threads = threads
    return ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])


def ort_feeds(session, batch: dict) -> dict:
    return {i.name: batch[i.name].detach().cpu().numpy().astype(np.float32) for i in session.get_inputs()}


def median_latency_ms(fn, runs: int = 20, warmup: int = 3) -> float:
    """Median wall time of ``fn()`` over ``runs`` calls, after ``warmup`` untimed ones."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(runs):
        tic = time.perf_counter()
        fn()
        times.append((time.perf_counter() - tic) * 1000.0)
    return statistics.median(times)


def _cmd_export(args) -> int:
    from eventdc.checkpoint import load_checkpoint, model_from_checkpoint, resolve_checkpoint
    from eventdc.evaluate import build_eval_dataset
    from eventdc.infer import as_batch, check_inputs, event_channels_of, pad_inputs, predict

    from eventdc.io import check_output

    if args.format != "onnx":
        raise EventDCError(f"unknown format {args.format!r} (supported: onnx)")
    out = check_output(args.out, "--out", suffixes=(".onnx",), inputs={"--checkpoint": args.checkpoint},
                       datasets={"--data": args.data}, force=args.force)
    state = load_checkpoint(resolve_checkpoint(args.checkpoint))
    model = model_from_checkpoint(state, use_ema=not args.no_ema)
    cfg = state["config"]
    root = args.data or cfg["data"]["root"]
    dataset = build_eval_dataset(root, args.split, cfg["data"])
    sample = as_batch(dataset[0])
    check_inputs(sample, event_channels_of(state), root)
    multiple = int(getattr(model, "size_multiple", 32))
    padded = pad_inputs({k: sample[k] for k in INPUTS if k in sample}, multiple)
    metadata = {"eventdc_model_spec": state["model_spec"], "representation": cfg["data"]["representation"],
                "event_window_us": state.get("event_window_us"), "size_multiple": multiple,
                "export_size_hw": list(padded["rgb"].shape[-2:]), "checkpoint_step": state.get("step")}
    staging = out.with_name(f".{out.name}.unchecked")
    export_onnx(model, padded, staging, args.opset, args.dynamic, metadata)
    try:
        session = ort_session(staging, args.threads)
        feeds = ort_feeds(session, padded)
        H, W = sample["rgb"].shape[-2:]
        ort_pred = session.run(["pred"], feeds)[0][..., :H, :W]
        torch_pred = predict(model, sample).numpy()
        diff = float(np.abs(ort_pred - torch_pred).max())
        if not diff <= args.tolerance:
            raise EventDCError(f"parity check failed: max |onnxruntime - torch| = {diff:.3g} m > "
                               f"{args.tolerance:g} m (file not written)", out)
        ort_ms = median_latency_ms(lambda: session.run(["pred"], feeds), args.runs, args.warmup)
        torch_ms = median_latency_ms(lambda: predict(model, sample), args.runs, args.warmup)
        staging.replace(out)
    finally:
        staging.unlink(missing_ok=True)
    Hp, Wp = padded["rgb"].shape[-2:]
    print(f"wrote {out} (opset {args.opset}, {Wp}x{Hp}{', dynamic H/W' if args.dynamic else ''})")
    print(f"parity on {dataset.samples[0].key if hasattr(dataset, 'samples') else 'sample 0'}: "
          f"max |ORT - torch| = {diff:.2e} m (tolerance {args.tolerance:g} m)")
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
    p.add_argument("--opset", type=number(int, 17), default=17, help="ONNX opset, 17 or newer")
    p.add_argument("--dynamic", action="store_true", help="dynamic batch, height and width axes")
    p.add_argument("--tolerance", type=nonneg_float, default=1e-3, help="parity tolerance in metres")
    p.add_argument("--runs", type=positive_int, default=20, help="timed runs of the latency comparison")
    p.add_argument("--warmup", type=nonneg_int, default=3, help="untimed runs before them")
    p.add_argument("--threads", type=nonneg_int, default=0, help="onnxruntime intra-op threads (0 = default)")
    p.add_argument("--no-ema", action="store_true", help="export the raw weights even if EMA weights exist")
    p.add_argument("--force", action="store_true", help="overwrite --out even if it is a checkpoint")
    p.set_defaults(func=_cmd_export)
