"""``eventdc infer``: dense depth for samples of any size, from a checkpoint.

EventDC needs H and W to be multiples of 32. ``predict`` pads the inputs at the bottom and right
(RGB by edge replication; sparse depth and events with zeros, i.e. "no measurement", "no events"),
runs the model and crops the prediction back, so K and every pixel keep their meaning.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Iterator

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from eventdc.errors import EventDCError

# Inputs a model reads, and how each is padded.
_PAD_MODE = {"rgb": "replicate", "sparse": "constant", "events": "constant"}


def padded_size(height: int, width: int, multiple: int = 32) -> tuple[int, int]:
    return -(-height // multiple) * multiple, -(-width // multiple) * multiple


def pad_inputs(batch: dict, multiple: int = 32) -> dict:
    """A copy of ``batch`` whose image inputs are padded (bottom, right) to a multiple of ``multiple``."""
    H, W = batch["rgb"].shape[-2:]
    Hp, Wp = padded_size(H, W, multiple)
    if (Hp, Wp) == (H, W):
        return batch
    out = dict(batch)
    for key, mode in _PAD_MODE.items():
        if key in batch:
            out[key] = F.pad(batch[key], (0, Wp - W, 0, Hp - H), mode=mode)
    return out


def check_inputs(batch: dict, event_channels: int | None = None, source=None) -> None:
    """Sizes agree between modalities, and the event channels match what the model was trained on."""
    H, W = batch["rgb"].shape[-2:]
    for key in ("sparse", "events", "gt"):
        if key in batch and tuple(batch[key].shape[-2:]) != (H, W):
            h, w = batch[key].shape[-2:]
            raise EventDCError(f"{key} is {w}x{h} but rgb is {W}x{H}", source)
    if event_channels is not None and "events" in batch and batch["events"].shape[-3] != event_channels:
        raise EventDCError(f"events have {batch['events'].shape[-3]} channels but the model was trained "
                           f"with {event_channels} (representation mismatch)", source)


@torch.no_grad()
def predict(model: nn.Module, batch: dict, multiple: int | None = None) -> torch.Tensor:
    """``pred`` (B×1×H×W, m) at the input's own size, for a batch of any H, W."""
    multiple = multiple or int(getattr(model, "size_multiple", 32))
    H, W = batch["rgb"].shape[-2:]
    try:
        out = model(pad_inputs(batch, multiple))
    except KeyError as exc:
        raise EventDCError(f"the model needs input {exc} (for K, pass --calib)") from None
    return out["pred"][..., :H, :W].float()


def event_channels_of(state: dict) -> int:
    """The event channels the checkpoint's model was trained on."""
    from eventdc.events.representations import make_representation

    if state.get("event_channels"):
        return int(state["event_channels"])
    return make_representation(**state["config"]["data"]["representation"]).channels


# -- inputs -------------------------------------------------------------------------------------
def as_batch(sample: dict) -> dict:
    """A dataset sample (C×H×W tensors) as a batch of one."""
    return {k: (v[None] if torch.is_tensor(v) else v) for k, v in sample.items()}


def samples_from_dir(path: Path, representation, split: str, index: int | None) -> Iterator[tuple[str, dict]]:
    """(``SEQUENCE/NNNNNN``, batch) for a dataset root, or one sequence folder inside it."""
    from eventdc.datasets.eventdc_dataset import EventDCDataset

    root, only_seq = path, None
    if not (path / "meta.yaml").is_file() and (path.parent / "meta.yaml").is_file():
        root, only_seq = path.parent, path.name
    dataset = EventDCDataset(root, split, representation=representation)
    keep = [i for i, ref in enumerate(dataset.samples)
            if (only_seq is None or ref.sequence == only_seq) and (index is None or ref.index == index)]
    if not keep:
        raise EventDCError(f"no sample{'' if index is None else f' with index {index}'} in split "
                           f"{split!r}", path)
    for i in keep:
        yield dataset.samples[i].key, as_batch(dataset[i])


def rgb_tensor(rgb, source=None) -> torch.Tensor:
    """3 x H x W float32 in [0, 1] from a numpy H x W x 3 or a torch 3 x H x W image, uint8 (0-255,
    divided by 255 as the datasets do) or float in [0, 1]."""
    if torch.is_tensor(rgb):
        t = rgb.detach().cpu()
        t = t[0] if t.ndim == 4 and t.shape[0] == 1 else t
        if t.ndim != 3 or t.shape[0] != 3:
            raise EventDCError(f"an rgb tensor must be 3 x H x W, got shape {tuple(rgb.shape)}", source)
    else:
        a = np.asarray(rgb)
        if a.ndim != 3 or a.shape[2] != 3:
            raise EventDCError(f"an rgb array must be H x W x 3, got shape {a.shape}", source)
        t = torch.from_numpy(np.ascontiguousarray(a.transpose(2, 0, 1)))
    if t.dtype == torch.uint8:
        return t.float() / 255.0
    t = t.float()
    if not torch.isfinite(t).all() or t.min() < 0 or t.max() > 1:
        raise EventDCError("a float rgb image must hold values in [0, 1] (uint8 images: 0-255)", source)
    return t


def plane_tensor(value, name: str, channels: bool = False, source=None) -> torch.Tensor:
    """1 x H x W (or C x H x W with ``channels``) float32 from numpy or torch; H x W is one channel."""
    t = value.detach().cpu() if torch.is_tensor(value) else torch.from_numpy(np.asarray(value))
    t = t[0] if t.ndim == 4 and t.shape[0] == 1 else t
    t = t[None] if t.ndim == 2 and not channels else t
    if t.ndim != 3 or (not channels and t.shape[0] != 1):
        raise EventDCError(f"{name} must be {'C x H x W' if channels else 'H x W'}, got shape "
                           f"{tuple(value.shape)}", source)
    return t.float().contiguous()


def events_tensor(stream, representation, height: int, width: int, timestamp_us: int | None,
                  window_us: tuple[int, int], source=None) -> torch.Tensor:
    """``representation`` of ``stream`` on the H x W grid: the events in ``window_us`` (relative, µs)
    around ``timestamp_us``, or every event when it is None (as the datasets' ``to_tensors`` does)."""
    if (stream.width, stream.height) != (width, height):
        raise EventDCError(f"events are {stream.width}x{stream.height} but the RGB image is {width}x{height}",
                           source)
    window = None
    if timestamp_us is not None:
        window = (int(timestamp_us) + int(window_us[0]), int(timestamp_us) + int(window_us[1]))
        stream = stream.slice_time(*window)
    if len(stream) == 0:
        raise EventDCError("no events in the window" + ("" if window is None else
                           f" [{window[0]}, {window[1]}) us"), source)
    return representation(stream, height, width, window=window)


def make_batch(rgb, sparse, events, representation, *, K=None, timestamp_us: int | None = None,
               window_us: tuple[int, int] = (-15000, 15000), sources: dict | None = None) -> dict:
    """A batch of one from arrays (numpy or torch): ``rgb`` (:func:`rgb_tensor`), ``sparse`` H x W
    metres, ``events`` an EventStream (:func:`events_tensor`) or an already represented C x H x W
    array, ``K`` 3 x 3 or None. ``sources`` names the file of each input in errors."""
    from eventdc.events.stream import EventStream

    src = sources or {}
    image = rgb_tensor(rgb, src.get("rgb"))
    H, W = image.shape[-2:]
    depth = plane_tensor(sparse, "sparse depth", source=src.get("sparse"))
    if tuple(depth.shape[-2:]) != (H, W):
        raise EventDCError(f"sparse depth is {depth.shape[-1]}x{depth.shape[-2]} but the RGB image is {W}x{H}",
                           src.get("sparse"))
    if not torch.isfinite(depth).all() or (depth < 0).any():
        raise EventDCError("sparse depth must be finite metres >= 0 (0 = no measurement)", src.get("sparse"))
    if isinstance(events, EventStream):
        grid = events_tensor(events, representation, H, W, timestamp_us, window_us, src.get("events"))
    elif timestamp_us is not None:
        raise EventDCError("timestamp_us selects events from an EventStream, not from a represented array")
    else:
        grid = plane_tensor(events, "events", channels=True, source=src.get("events"))
    batch = {"rgb": image[None], "sparse": depth[None], "events": grid[None]}
    if K is not None:  # no made-up intrinsics: a model that needs K asks for them
        K = torch.as_tensor(np.asarray(K, dtype=np.float32))
        if K.shape != (3, 3):
            raise EventDCError(f"K must be a 3x3 matrix, got shape {tuple(K.shape)}", src.get("K"))
        batch["K"] = K[None]
    check_inputs(batch, source=src.get("events"))
    return batch


def sample_from_files(rgb: str, sparse: str, events: str, representation, calib: str | None,
                      timestamp_us: int | None, window_us: tuple[int, int]) -> dict:
    """A batch of one from an RGB PNG, a uint16 sparse-depth PNG and an event file (any format)."""
    from eventdc.events import read_events
    from eventdc.io import read_depth, read_rgb, read_yaml

    K = None
    if calib:
        K = np.asarray((read_yaml(calib) or {}).get("K", []), dtype=np.float64)
        if K.shape != (3, 3):
            raise EventDCError(f"K must be a 3x3 matrix, got shape {K.shape}", calib)
    return make_batch(read_rgb(rgb), read_depth(sparse), read_events(events), representation, K=K,
                      timestamp_us=timestamp_us, window_us=window_us,
                      sources={"rgb": rgb, "sparse": sparse, "events": events, "K": calib})


# -- command ------------------------------------------------------------------------------------
def write_prediction(out: Path, key: str, depth: np.ndarray) -> None:
    from eventdc.io import write_depth, write_rgb
    from eventdc.viz import colorize_depth

    write_depth(out / "depth" / f"{key}.png", depth)
    write_rgb(out / "color" / f"{key}.png", colorize_depth(depth))


def _cmd_infer(args) -> int:
    from tqdm import tqdm

    from eventdc.checkpoint import load_checkpoint, model_from_checkpoint, resolve_checkpoint
    from eventdc.events.representations import make_representation
    from eventdc.io import check_output
    from eventdc.train import resolve_device, to_device

    out = check_output(args.out, "--out", folder=True, force=args.force,
                       inputs={f"--{n}": getattr(args, n) for n in ("checkpoint", "rgb", "sparse", "events", "calib")},
                       datasets={"--sample": args.sample})
    state = load_checkpoint(resolve_checkpoint(args.checkpoint))
    model = model_from_checkpoint(state, use_ema=not args.no_ema)
    device = resolve_device(args.device)
    model.to(device)
    data_cfg = state["config"]["data"]
    representation = make_representation(**data_cfg["representation"])
    if args.sample:
        items = samples_from_dir(Path(args.sample), representation, args.split, args.index)
    else:
        missing = [n for n in ("rgb", "sparse", "events") if getattr(args, n) is None]
        if missing:
            raise EventDCError("give --sample DIR, or all of --rgb, --sparse and --events "
                               f"(missing: {', '.join('--' + m for m in missing)})")
        # The training data's window; PAPER.md's +-15 ms when the checkpoint does not record one.
        window = tuple(args.window_us or state.get("event_window_us") or (-15000, 15000))
        # Named after the RGB image: several inferences can share one --out.
        items = iter([(Path(args.rgb).stem, sample_from_files(args.rgb, args.sparse, args.events, representation,
                                                              args.calib, args.timestamp_us, window))])
    count = 0
    for key, batch in tqdm(items, desc="infer", unit=" samples", disable=args.no_progress):
        check_inputs(batch, event_channels_of(state), args.sample or args.rgb)
        depth = predict(model, to_device(batch, device))[0, 0].cpu().numpy()
        write_prediction(out, key, depth)
        count += 1
    print(f"wrote {count} depth maps to {out / 'depth'} (uint16 PNG, m x 256) and {out / 'color'} (colourised)")
    return 0


def add_parser(subparsers) -> None:
    from eventdc.checks import add_window_argument, any_int, nonneg_int

    p = subparsers.add_parser("infer", formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--checkpoint", required=True, help="a checkpoint file, or the name of shipped weights "
                                                      "(`eventdc pretrained list`)")
    p.add_argument("--sample", help="an eventdc dataset folder, or one sequence folder inside it")
    p.add_argument("--split", default="all", help="with --sample: train, val, test or all")
    p.add_argument("--index", type=nonneg_int, help="with --sample: only the sample with this frame index")
    p.add_argument("--rgb", help="8-bit RGB PNG; the outputs are named after it (--out/depth/NAME.png)")
    p.add_argument("--sparse", help="uint16 sparse-depth PNG (m x 256)")
    p.add_argument("--events", help="event file, any supported format")
    p.add_argument("--timestamp-us", type=any_int, help="image time in µs, on the event file's clock; events in "
                                                         "the window around it are used (default: every event "
                                                         "in the file)")
    add_window_argument(p, None, "--timestamp-us (default: the training data's)")
    p.add_argument("--calib", help="calib.yaml with K, for models that use intrinsics")
    p.add_argument("--out", required=True, help="output folder: depth/ (uint16 PNG, m x 256) and color/")
    p.add_argument("--device", default="auto", help="cpu, cuda, cuda:N or auto")
    p.add_argument("--no-ema", action="store_true", help="use the raw weights even if EMA weights exist")
    p.add_argument("--force", action="store_true", help="write --out even into an eventdc dataset")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (the result line is still printed)")
    p.set_defaults(func=_cmd_infer)
