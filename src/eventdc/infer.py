"""``eventdc infer``: dense depth for samples of any size, from a checkpoint.

The inputs come from an eventdc dataset folder, or from files (an RGB PNG, a sparse-depth PNG, an
event file); the padding to the model's size multiple and back is :func:`eventdc.runtime.batch.predict`.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Iterator

import numpy as np

from eventdc.errors import EventDCError
from eventdc.runtime.batch import (DEFAULT_WINDOW_US, as_batch, check_inputs, event_channels_of, event_window_of,
                                   make_batch, needs_point_times, predict)
from eventdc.runtime.device import resolve_device, to_device


# -- inputs -------------------------------------------------------------------------------------
def samples_from_dir(path: Path, representation, split: str, index: int | None,
                     point_times: bool = False) -> Iterator[tuple[str, dict]]:
    """(``SEQUENCE/NNNNNN``, batch) for a dataset root, or one sequence folder inside it; with
    ``point_times``, each batch has ``sparse_time`` (the model's deskew reads it)."""
    from eventdc.datasets.eventdc_dataset import EventDCDataset

    root, only_seq = path, None
    if not (path / "meta.yaml").is_file() and (path.parent / "meta.yaml").is_file():
        root, only_seq = path.parent, path.name
    dataset = EventDCDataset(root, split, representation=representation, point_times=point_times)
    keep = [i for i, ref in enumerate(dataset.samples)
            if (only_seq is None or ref.sequence == only_seq) and (index is None or ref.index == index)]
    if not keep:
        raise EventDCError(f"no sample{'' if index is None else f' with index {index}'} in split "
                           f"{split!r}", path)
    for i in keep:
        yield dataset.samples[i].key, as_batch(dataset[i])


def sample_from_files(rgb: str, sparse: str, events: str, representation, calib: str | None = None,
                      timestamp_us: int | None = None, window_us: tuple[int, int] | None = None,
                      point_times: bool = False) -> dict:
    """A batch of one from an RGB PNG, a uint16 sparse-depth PNG and an event file (any format), with
    ``K`` from ``calib`` (calib.yaml) and, with ``point_times``, ``sparse_time`` from its LiDAR sweep."""
    from eventdc.datasets.layout import point_times_of, read_calib
    from eventdc.events import read_events
    from eventdc.io import read_depth, read_rgb

    depth = read_depth(sparse)
    calibration = read_calib(Path(calib)) if calib else None
    times = point_times_of(depth, calibration) if point_times and calibration else None
    return make_batch(read_rgb(rgb), depth, read_events(events), representation,
                      K=None if calibration is None else calibration["K"], sparse_time=times,
                      timestamp_us=timestamp_us, window_us=tuple(window_us or DEFAULT_WINDOW_US),
                      sources={"rgb": rgb, "sparse": sparse, "events": events, "K": calib, "sparse_time": calib})


# -- command ------------------------------------------------------------------------------------
def write_prediction(out: Path, key: str, depth: np.ndarray) -> None:
    """``out/depth/KEY.png`` (uint16, m x 256) and ``out/color/KEY.png`` (colourised)."""
    from eventdc.io import write_depth, write_rgb
    from eventdc.viz import colorize_depth

    write_depth(out / "depth" / f"{key}.png", depth)
    write_rgb(out / "color" / f"{key}.png", colorize_depth(depth))


def infer(checkpoint: str | os.PathLike, out: str | os.PathLike, *, sample: str | os.PathLike | None = None,
          split: str = "all", index: int | None = None, rgb: str | None = None, sparse: str | None = None,
          events: str | None = None, calib: str | None = None, timestamp_us: int | None = None,
          window_us: tuple[int, int] | None = None, device: str = "auto", use_ema: bool = True,
          progress: bool = True) -> int:
    """Depth maps of ``checkpoint`` (a file or shipped weights' name) into ``out`` (:func:`write_prediction`):
    for the samples of a dataset folder (``sample``: its root or one sequence folder; ``split``,
    ``index``), or for one sample from files (``rgb``, ``sparse``, ``events``, optional ``calib``:
    calib.yaml with K and, for a deskewing model, the LiDAR sweep), named after the RGB image. ``window_us``: the events around ``timestamp_us`` (default:
    the training data's window). Returns the number of depth maps written."""
    from tqdm import tqdm

    from eventdc.checkpoint import load_checkpoint, model_from_checkpoint
    from eventdc.events.representations import make_representation
    from eventdc.pretrained import resolve_checkpoint

    state = load_checkpoint(resolve_checkpoint(checkpoint))
    model = model_from_checkpoint(state, use_ema=use_ema)
    target = resolve_device(device)
    model.to(target)
    representation = make_representation(**state["config"]["data"]["representation"])
    point_times = needs_point_times(state)
    if sample:
        items = samples_from_dir(Path(sample), representation, split, index, point_times)
    else:
        missing = [n for n, v in (("rgb", rgb), ("sparse", sparse), ("events", events)) if v is None]
        if missing:
            raise EventDCError("give --sample DIR, or all of --rgb, --sparse and --events "
                               f"(missing: {', '.join('--' + m for m in missing)})")
        window = tuple(window_us or event_window_of(state))
        # Named after the RGB image: several inferences can share one out folder.
        items = iter([(Path(rgb).stem, sample_from_files(rgb, sparse, events, representation, calib, timestamp_us,
                                                          window, point_times))])
    count = 0
    for key, batch in tqdm(items, desc="infer", unit=" samples", disable=not progress):
        check_inputs(batch, event_channels_of(state), sample or rgb)
        depth = predict(model, to_device(batch, target))[0, 0].cpu().numpy()
        write_prediction(Path(out), key, depth)
        count += 1
    return count


def _cmd_infer(args) -> int:
    from eventdc.io import check_output

    out = check_output(args.out, "--out", folder=True, force=args.force,
                       inputs={f"--{n}": getattr(args, n) for n in ("checkpoint", "rgb", "sparse", "events", "calib")},
                       datasets={"--sample": args.sample})
    count = infer(args.checkpoint, out, sample=args.sample, split=args.split, index=args.index, rgb=args.rgb,
                  sparse=args.sparse, events=args.events, calib=args.calib, timestamp_us=args.timestamp_us,
                  window_us=args.window_us, device=args.device, use_ema=not args.no_ema,
                  progress=not args.no_progress)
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
    p.add_argument("--calib", help="calib.yaml with K (eventdc-tiny needs it) and, for its deskew, the LiDAR "
                                   "sweep (docs/dataset-format.md)")
    p.add_argument("--out", required=True, help="output folder: depth/ (uint16 PNG, m x 256) and color/")
    p.add_argument("--device", default="auto", help="cpu, cuda, cuda:N or auto")
    p.add_argument("--no-ema", action="store_true", help="use the raw weights even if EMA weights exist")
    p.add_argument("--force", action="store_true", help="write --out even into an eventdc dataset")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (the result line is still printed)")
    p.set_defaults(func=_cmd_infer)
