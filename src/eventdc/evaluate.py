"""``eventdc eval``: the metrics of a checkpoint, or of a non-learned method, on a dataset split.

Predictions (and the sparse maps that define ``lidar_fov``) are scored as they are stored: quantised
to the uint16 PNG grid (1/256 m, KITTI). So the numbers printed here are exactly those
``eventdc metrics`` computes on the ``--save-pred`` folders.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.utils.data import Subset

from eventdc.errors import EventDCError
from eventdc.io import DEPTH_SCALE, depth_to_png16
from eventdc.metrics import MetricAccumulator


def quantize_depth(depth_m: np.ndarray) -> np.ndarray:
    """The depth a uint16 PNG stores (what ``read_depth`` of ``write_depth(depth_m)`` returns)."""
    return depth_to_png16(depth_m).astype(np.float32) / DEPTH_SCALE


def _motion_is_real(dataset, sequence: str, index: int) -> bool:
    """Whether the sample has a motion mask on disk (the dataset gives zeros when it has none)."""
    layout = getattr(dataset, "layout", None)
    if layout is None:
        return True
    from eventdc.datasets.layout import frame_name

    return (layout.root / sequence / "motion" / f"{frame_name(index)}.png").is_file()


def evaluate(model: nn.Module, dataset, *, device: torch.device | str = "cpu", batch_size: int = 1,
             num_workers: int = 0, max_samples: int = 0, save_dir: str | Path | None = None,
             min_depth: float | None = None, max_depth: float | None = None, progress: bool = True,
             event_channels: int | None = None) -> dict:
    """Per-region metrics (all / dynamic / static / lidar_fov / depth bins) of ``model`` over ``dataset``.

    With ``save_dir``, writes ``pred/``, ``gt/``, ``sparse/`` and (when the data has masks) ``motion/``,
    each as ``SEQUENCE/NNNNNN.png``: ``eventdc metrics --pred D/pred --gt D/gt --sparse D/sparse
    --motion D/motion`` re-scores them. An empty selection (no valid GT pixel) is an error.
    """
    return evaluate_at_caps(model, dataset, {"": max_depth}, device=device, batch_size=batch_size,
                            num_workers=num_workers, max_samples=max_samples, save_dir=save_dir,
                            min_depth=min_depth, progress=progress, event_channels=event_channels)[""]


def evaluate_at_caps(model: nn.Module, dataset, caps: dict[str, float | None], *, device: torch.device | str = "cpu",
                     batch_size: int = 1, num_workers: int = 0, max_samples: int = 0,
                     save_dir: str | Path | None = None, min_depth: float | None = None, progress: bool = True,
                     event_channels: int | None = None) -> dict[str, dict]:
    """``evaluate`` at each ``max_depth`` of ``caps`` (name -> cap in m, ``None``: no cap), from one
    inference pass: ``{name: results}``, each equal to ``evaluate(..., max_depth=cap)``."""
    from tqdm import tqdm

    from eventdc.datasets.layout import frame_name
    from eventdc.infer import check_inputs, predict
    from eventdc.io import write_depth, write_mask
    from eventdc.train import make_loader, to_device

    root = getattr(getattr(dataset, "layout", None), "root", None)
    if len(dataset) == 0:
        raise EventDCError("the split has no samples", root)
    if max_samples < 0:
        raise EventDCError(f"empty selection: --max-samples must be 0 (the whole split) or more, got {max_samples}")
    # A bad range fails before any inference.
    accumulators = {name: MetricAccumulator(min_depth=min_depth, max_depth=cap) for name, cap in caps.items()}
    subset = Subset(dataset, range(min(max_samples, len(dataset)))) if max_samples else dataset
    loader = make_loader(subset, batch_size, num_workers)
    save_dir = Path(save_dir) if save_dir else None
    model.eval()
    for batch in tqdm(loader, desc="eval", unit=" batches", disable=not progress, leave=False):
        check_inputs(batch, event_channels)
        pred = predict(model, to_device(batch, torch.device(device))).cpu().numpy()
        meta = batch["meta"]
        for b in range(len(pred)):
            seq, idx = meta["sequence"][b], int(meta["index"][b])
            depth = quantize_depth(pred[b, 0])
            gt = batch["gt"][b, 0].numpy()
            sparse = quantize_depth(batch["sparse"][b, 0].numpy())
            motion = batch["motion"][b, 0].numpy() > 0 if _motion_is_real(dataset, seq, idx) else None
            for acc in accumulators.values():
                acc.add(depth, gt, motion, sparse)
            if save_dir is not None:
                name = f"{seq}/{frame_name(idx)}.png"
                write_depth(save_dir / "pred" / name, depth)
                write_depth(save_dir / "gt" / name, gt)
                write_depth(save_dir / "sparse" / name, sparse)
                if motion is not None:
                    write_mask(save_dir / "motion" / name, motion)
    return {name: acc.require_result(root) for name, acc in accumulators.items()}


def build_eval_dataset(root: str, split: str, data_config: dict | None = None):
    """The ``split`` of ``root``, read the way the checkpoint's data config says (default: eventdc)."""
    from eventdc.config import DEFAULTS
    from eventdc.train import make_dataset

    return make_dataset({**DEFAULTS["data"], **(data_config or {}), "root": root}, split)


@dataclass
class Method:
    """What ``evaluate`` runs: a model, the data config its dataset is read with, its event channels."""

    model: nn.Module
    label: str
    data_config: dict | None = None
    event_channels: int | None = None


def load_method(checkpoint: str | None = None, model: str | None = None, use_ema: bool = True) -> Method:
    """A trained model from ``checkpoint`` (a file or a pretrained name), or a non-learned ``model`` by name.

    With both, the checkpoint must be of that model.
    """
    from eventdc.checkpoint import load_checkpoint, model_from_checkpoint, resolve_checkpoint
    from eventdc.infer import event_channels_of
    from eventdc.models import build_model

    if not checkpoint and not model:
        raise EventDCError("give --checkpoint CKPT (a trained model) or --model NAME (a non-learned method)")
    if checkpoint:
        state = load_checkpoint(resolve_checkpoint(checkpoint))
        net = model_from_checkpoint(state, use_ema=use_ema, expect_model=model)
        return Method(net, f"{state['model_spec']['name']} ({checkpoint})", state["config"]["data"],
                      event_channels_of(state))
    net = build_model(model)
    if any(p.numel() for p in net.parameters()):
        raise EventDCError(f"model {model!r} is learned: give its --checkpoint")
    return Method(net, model)


def evaluate_method(method: Method, root: str | Path, split: str = "test", *, device: torch.device | str = "cpu",
                    **options) -> dict:
    """``evaluate`` of ``method`` on the ``split`` of ``root``, read the way the method was trained on."""
    method.model.to(device)
    dataset = build_eval_dataset(str(root), split, method.data_config)
    return evaluate(method.model, dataset, device=device, event_channels=method.event_channels, **options)


def _cmd_eval(args) -> int:
    from eventdc.io import check_output
    from eventdc.metrics import markdown_table, write_json
    from eventdc.train import resolve_device

    inputs = {"--checkpoint": args.checkpoint}
    if args.json:
        check_output(args.json, "--json", suffixes=(".json",), inputs=inputs, datasets={"--data": args.data})
    if args.save_pred:
        check_output(args.save_pred, "--save-pred", folder=True, inputs=inputs, datasets={"--data": args.data},
                     force=args.force)
    method = load_method(args.checkpoint, args.model, use_ema=not args.no_ema)
    device = resolve_device(args.device)
    results = evaluate_method(method, args.data, args.split, device=device, batch_size=args.batch_size,
                              num_workers=args.workers, max_samples=args.max_samples, save_dir=args.save_pred,
                              min_depth=args.min_depth, max_depth=args.max_depth)
    print(f"{method.label} on {args.data} [{args.split}]")
    print(markdown_table(results))
    if args.json:
        write_json(args.json, results)
        print(f"wrote {args.json}")
    if args.save_pred:
        d = Path(args.save_pred)
        motion = f" --motion {d / 'motion'}" if (d / "motion").is_dir() else ""
        print(f"wrote predictions to {d / 'pred'}; re-score with: eventdc metrics --pred {d / 'pred'} "
              f"--gt {d / 'gt'} --sparse {d / 'sparse'}{motion}")
    return 0


def add_parser(subparsers) -> None:
    from eventdc.checks import nonneg_int, positive_int
    from eventdc.metrics import add_depth_range_arguments

    p = subparsers.add_parser("eval", formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--data", required=True, help="dataset folder (eventdc layout)")
    p.add_argument("--split", default="test", choices=["train", "val", "test", "all"], help="split of --data to score")
    p.add_argument("--checkpoint", help="a checkpoint written by `eventdc train`, or the name of shipped "
                                        "weights (`eventdc pretrained list`)")
    p.add_argument("--model", help="a non-learned method by name (e.g. nearest), or the model the "
                                   "checkpoint must be of")
    p.add_argument("--json", help="write the metrics here (.json, the `eventdc metrics` format)")
    p.add_argument("--save-pred", help="write pred/, gt/, sparse/ and motion/ PNG folders here")
    p.add_argument("--batch-size", type=positive_int, default=1, help="samples per forward pass")
    p.add_argument("--workers", type=nonneg_int, default=0, help="data-loader processes (0 = in this process)")
    p.add_argument("--max-samples", type=nonneg_int, default=0, help="score the first N samples; 0 = the whole split")
    add_depth_range_arguments(p)
    p.add_argument("--device", default="auto", help="cpu, cuda, cuda:N or auto")
    p.add_argument("--no-ema", action="store_true", help="use the raw weights even if EMA weights exist")
    p.add_argument("--force", action="store_true", help="write --save-pred even into an eventdc dataset")
    p.set_defaults(func=_cmd_eval)
