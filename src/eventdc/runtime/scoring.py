"""A model (or a non-learned method) scored over a dataset split: what ``eventdc eval``, training's
validation and the demo compute.

Predictions (and the sparse maps that define ``lidar_fov``) are scored as they are stored: quantised
to the uint16 PNG grid (1/256 m, KITTI). So the numbers here are exactly those ``eventdc metrics``
computes on the ``save_dir`` folders.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.utils.data import Subset

from eventdc.errors import EventDCError
from eventdc.io import DEPTH_SCALE, depth_to_png16
from eventdc.metrics import MetricAccumulator
from eventdc.runtime.batch import check_inputs, event_channels_of, predict
from eventdc.runtime.data import build_eval_dataset, make_loader
from eventdc.runtime.device import to_device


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
                     event_channels: int | None = None,
                     on_image: Callable[[ScoredImage], None] | None = None) -> dict[str, dict]:
    """``evaluate`` at each ``max_depth`` of ``caps`` (name -> cap in m, ``None``: no cap), from one
    inference pass: ``{name: results}``, each equal to ``evaluate(..., max_depth=cap)``. ``on_image``
    sees each :class:`ScoredImage` as it is scored (per-image values without a second pass)."""
    from eventdc.datasets.layout import frame_name
    from eventdc.io import write_depth, write_mask

    root = getattr(getattr(dataset, "layout", None), "root", None)
    if len(dataset) == 0:
        raise EventDCError("the split has no samples", root)
    if max_samples < 0:
        raise EventDCError(f"empty selection: --max-samples must be 0 (the whole split) or more, got {max_samples}")
    # A bad range fails before any inference.
    accumulators = {name: MetricAccumulator(min_depth=min_depth, max_depth=cap) for name, cap in caps.items()}
    save_dir = Path(save_dir) if save_dir else None
    images = scored_images(model, dataset, device=device, batch_size=batch_size, num_workers=num_workers,
                           max_samples=max_samples, progress=progress, event_channels=event_channels)
    for image in images:
        for acc in accumulators.values():
            acc.add(image.depth, image.gt, image.motion, image.sparse)
        if on_image is not None:
            on_image(image)
        if save_dir is not None:
            name = f"{image.sequence}/{frame_name(image.index)}.png"
            write_depth(save_dir / "pred" / name, image.depth)
            write_depth(save_dir / "gt" / name, image.gt)
            write_depth(save_dir / "sparse" / name, image.sparse)
            if image.motion is not None:
                write_mask(save_dir / "motion" / name, image.motion)
    return {name: acc.require_result(root) for name, acc in accumulators.items()}


@dataclass
class ScoredImage:
    """One test image as it is scored: the prediction and sparse map as stored (``quantize_depth``), the GT,
    and the motion mask (None where the sample has none on disk), all H×W."""

    sequence: str
    index: int
    depth: np.ndarray
    gt: np.ndarray
    sparse: np.ndarray
    motion: np.ndarray | None


def scored_images(model: nn.Module, dataset, *, device: torch.device | str = "cpu", batch_size: int = 1,
                  num_workers: int = 0, max_samples: int = 0, progress: bool = False,
                  event_channels: int | None = None):
    """``model``'s prediction of each sample of ``dataset`` (the first ``max_samples``; 0: all), as
    :class:`ScoredImage`: what ``evaluate`` scores, one image at a time."""
    from tqdm import tqdm

    subset = Subset(dataset, range(min(max_samples, len(dataset)))) if max_samples else dataset
    model.eval()
    for batch in tqdm(make_loader(subset, batch_size, num_workers), desc="eval", unit=" batches",
                      disable=not progress, leave=False):
        check_inputs(batch, event_channels)
        pred = predict(model, to_device(batch, torch.device(device))).cpu().numpy()
        meta = batch["meta"]
        for b in range(len(pred)):
            seq, idx = meta["sequence"][b], int(meta["index"][b])
            motion = batch["motion"][b, 0].numpy() > 0 if _motion_is_real(dataset, seq, idx) else None
            yield ScoredImage(seq, idx, quantize_depth(pred[b, 0]), batch["gt"][b, 0].numpy(),
                              quantize_depth(batch["sparse"][b, 0].numpy()), motion)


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
    from eventdc.checkpoint import load_checkpoint, model_from_checkpoint
    from eventdc.models import build_model
    from eventdc.pretrained import resolve_checkpoint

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
