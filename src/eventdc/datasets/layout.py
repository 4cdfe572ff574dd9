"""The eventdc dataset layout on disk (see docs/dataset-format.md): writer and reader.

    ROOT/meta.yaml
    ROOT/splits/{train,val,test}.txt          lines "SEQUENCE/NNNNNN"
    ROOT/SEQUENCE/rgb/NNNNNN.png              8-bit RGB
    ROOT/SEQUENCE/sparse/NNNNNN.png           uint16, metres x 256, 0 = invalid
    ROOT/SEQUENCE/gt/NNNNNN.png               uint16, metres x 256, 0 = invalid
    ROOT/SEQUENCE/motion/NNNNNN.png           optional uint8, non-zero = moving object
    ROOT/SEQUENCE/instance/NNNNNN.png         optional uint8/uint16 instance ids
    ROOT/SEQUENCE/lidar_motion/NNNNNN.png     optional KITTI flow PNG: at each sparse point, its image
                                              motion (px) from its capture to the image instant
    ROOT/SEQUENCE/events.h5                   DSEC layout, Blosc-zstd
    ROOT/SEQUENCE/timestamps.txt              "NNNNNN t_us" per line, RGB mid-exposure time
    ROOT/SEQUENCE/calib.yaml                  K (3x3), optional extrinsics and lidar_sweep

Every file is written atomically; ``timestamps.txt`` is written last for each sample, so a sample
is complete exactly when its line is there (interrupted runs resume from it).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np

from eventdc.errors import EventDCError
from eventdc.geometry import sweep_times
from eventdc.events.formats.dsec import DsecEventFile, DsecWriter
from eventdc.events.stream import EventStream
from eventdc.io import (read_depth, read_flow, read_mask, read_rgb, read_yaml, write_depth, write_flow, write_mask,
                        write_rgb, write_text, write_yaml)

SPLITS = ("train", "val", "test")
LAYOUT_VERSION = 1
REQUIRED_META = ("name", "width", "height", "depth_unit", "event_window_us")
# calib.yaml's rotating-LiDAR timing (geometry.sweep_times): revolutions per second, and how long
# before the image the sweep passes the LiDAR's forward axis.
SWEEP_KEYS = ("rate_hz", "latency_us")


def read_calib(path: Path, default_sweep: Callable[[], dict | None] | None = None) -> dict:
    """calib.yaml (docs/dataset-format.md), checked: ``K`` as a 3x3 array, and a ``lidar_sweep`` (its
    own, else ``default_sweep()`` where there is a camera_from_lidar) with the numbers it needs."""
    calib = read_yaml(path) or {}
    if not isinstance(calib, dict):
        raise EventDCError("calib.yaml must be a mapping with K", path)
    K = np.asarray(calib.get("K", []), dtype=np.float64)
    if K.shape != (3, 3):
        raise EventDCError(f"K must be a 3x3 matrix, got shape {K.shape}", path)
    calib["K"] = K
    sweep = calib.get("lidar_sweep")
    if sweep is None and default_sweep is not None and "camera_from_lidar" in (calib.get("extrinsics") or {}):
        sweep = default_sweep()
    if sweep is not None:
        missing = [k for k in SWEEP_KEYS if not isinstance(sweep.get(k), (int, float))]
        if missing or "camera_from_lidar" not in (calib.get("extrinsics") or {}):
            raise EventDCError(f"lidar_sweep needs numbers {', '.join(SWEEP_KEYS)} and "
                               f"extrinsics.camera_from_lidar (missing: {missing or 'the extrinsic'})", path)
        calib["lidar_sweep"] = sweep
    return calib


def point_times_of(sparse: np.ndarray, calib: dict) -> np.ndarray | None:
    """Each point's capture instant (``sparse_time``, s relative to the image) from a :func:`read_calib`
    calibration's sweep; None without one (a deskewing model then leaves the points where measured)."""
    sweep = calib.get("lidar_sweep")
    if sweep is None:
        return None
    return sweep_times(sparse, calib["K"], np.asarray(calib["extrinsics"]["camera_from_lidar"]),
                       sweep["rate_hz"], sweep["latency_us"])


def frame_name(index: int) -> str:
    return f"{int(index):06d}"


def make_meta(name: str, width: int, height: int, event_window_us: tuple[int, int] = (-15000, 15000),
              sensors: dict | None = None, generator: dict | None = None, **extra) -> dict:
    """The ``meta.yaml`` content. Depth is always metres (stored x 256 in the PNGs)."""
    return {"layout_version": LAYOUT_VERSION, "name": name, "width": int(width), "height": int(height),
            "depth_unit": "m", "depth_png_scale": 256, "event_window_us": [int(v) for v in event_window_us],
            "sensors": sensors or {}, "generator": generator or {}, **extra}


class SequenceWriter:
    """Writes one sequence folder; samples may arrive in any order, events in time order."""

    def __init__(self, root: Path, name: str, K: np.ndarray, extrinsics: dict | None = None,
                 lidar_sweep: dict | None = None):
        self.dir = root / name
        self.name = name
        self.dir.mkdir(parents=True, exist_ok=True)
        K = np.asarray(K, dtype=np.float64)
        if K.shape != (3, 3):
            raise EventDCError(f"K must be 3x3, got {K.shape}", self.dir / "calib.yaml")
        calib = {"K": K.tolist()}
        if extrinsics:
            calib["extrinsics"] = {k: np.asarray(v, dtype=np.float64).tolist() for k, v in extrinsics.items()}
        if lidar_sweep:
            calib["lidar_sweep"] = {k: float(lidar_sweep[k]) for k in SWEEP_KEYS}
        write_yaml(self.dir / "calib.yaml", calib)
        self._timestamps = read_timestamps(self.dir / "timestamps.txt") if (self.dir / "timestamps.txt").exists() else {}

    def has_sample(self, index: int) -> bool:
        return index in self._timestamps

    def add_sample(self, index: int, rgb: np.ndarray, sparse: np.ndarray, gt: np.ndarray, timestamp_us: int,
                   motion: np.ndarray | None = None, instance: np.ndarray | None = None,
                   lidar_motion: np.ndarray | None = None) -> None:
        name = frame_name(index) + ".png"
        write_rgb(self.dir / "rgb" / name, rgb)
        write_depth(self.dir / "sparse" / name, sparse)
        write_depth(self.dir / "gt" / name, gt)
        if motion is not None:
            write_mask(self.dir / "motion" / name, motion)
        if instance is not None:
            write_mask(self.dir / "instance" / name, instance)
        if lidar_motion is not None:
            write_flow(self.dir / "lidar_motion" / name, lidar_motion, sparse > 0)
        self._timestamps[int(index)] = int(timestamp_us)
        write_text(self.dir / "timestamps.txt",
                   "".join(f"{frame_name(i)} {t}\n" for i, t in sorted(self._timestamps.items())))

    def write_events(self, events: EventStream | Iterable[EventStream], width: int | None = None,
                     height: int | None = None) -> None:
        """Write the sequence's events (one stream or time-ordered chunks) as ``events.h5``."""
        chunks = [events] if isinstance(events, EventStream) else events
        writer = None
        try:
            for chunk in chunks:
                if writer is None:
                    writer = DsecWriter(self.dir / "events.h5", width or chunk.width, height or chunk.height)
                writer.write(chunk)
        except BaseException:
            if writer is not None:
                writer.abort()
            raise
        if writer is None:
            raise EventDCError("no event chunks given", self.dir / "events.h5")
        writer.close()


class DatasetWriter:
    """Create (or resume) a dataset in the eventdc layout."""

    def __init__(self, root: str | os.PathLike, meta: dict):
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        missing = [k for k in REQUIRED_META if k not in meta]
        if missing:
            raise EventDCError(f"meta lacks {missing}", self.root / "meta.yaml")
        self.meta = meta

    def sequence(self, name: str, K: np.ndarray, extrinsics: dict | None = None,
                 lidar_sweep: dict | None = None) -> SequenceWriter:
        if not name or "/" in name or name in ("splits",):
            raise EventDCError(f"invalid sequence name {name!r}", self.root)
        return SequenceWriter(self.root, name, K, extrinsics, lidar_sweep)

    def write_splits(self, splits: dict[str, list[str]]) -> None:
        for split, items in splits.items():
            if split not in SPLITS:
                raise EventDCError(f"unknown split {split!r} (choose from {SPLITS})", self.root / "splits")
            write_text(self.root / "splits" / f"{split}.txt", "".join(f"{item}\n" for item in items))

    def finish(self) -> None:
        """Write ``meta.yaml`` last: its presence marks a finished dataset."""
        write_yaml(self.root / "meta.yaml", self.meta)


def read_timestamps(path: Path) -> dict[int, int]:
    """``timestamps.txt`` of a sequence: frame index -> image time in µs (one "NNNNNN t_us" per line)."""
    out = {}
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        parts = line.split()
        try:
            out[int(parts[0])] = int(parts[1])
        except (IndexError, ValueError):
            raise EventDCError(f"line {n}: expected 'NNNNNN t_us', got {line!r}", path) from None
    return out


@dataclass
class SampleRef:
    sequence: str
    index: int

    @property
    def key(self) -> str:
        return f"{self.sequence}/{frame_name(self.index)}"


class EventDCLayout:
    """Read access to a dataset in the eventdc layout."""

    def __init__(self, root: str | os.PathLike):
        self.root = Path(root)
        if not self.root.is_dir():
            raise EventDCError("dataset folder not found", self.root)
        meta_path = self.root / "meta.yaml"
        if not meta_path.is_file():
            raise EventDCError("no meta.yaml: not an eventdc dataset, or one still being written", self.root)
        self.meta: dict[str, Any] = read_yaml(meta_path) or {}
        missing = [k for k in REQUIRED_META if k not in self.meta]
        if missing:
            raise EventDCError(f"missing keys {missing}", meta_path)
        self._timestamps: dict[str, dict[int, int]] = {}
        self._calib: dict[str, dict] = {}

    @property
    def size(self) -> tuple[int, int]:
        return int(self.meta["width"]), int(self.meta["height"])

    def split(self, name: str) -> list[SampleRef]:
        """Samples of a split, or of every sequence for ``all``."""
        if name == "all":
            return [SampleRef(seq, i) for seq in self.sequences() for i in sorted(self.timestamps(seq))]
        path = self.root / "splits" / f"{name}.txt"
        if not path.is_file():
            raise EventDCError(f"no split {name!r}", path)
        refs = []
        for n, line in enumerate(path.read_text().splitlines(), 1):
            line = line.strip()
            if not line:
                continue
            seq, _, idx = line.rpartition("/")
            if not seq or not idx.isdigit():
                raise EventDCError(f"line {n}: expected 'SEQUENCE/NNNNNN', got {line!r}", path)
            refs.append(SampleRef(seq, int(idx)))
        return refs

    def sequences(self) -> list[str]:
        return sorted(p.name for p in self.root.iterdir() if (p / "timestamps.txt").is_file())

    def timestamps(self, sequence: str) -> dict[int, int]:
        if sequence not in self._timestamps:
            path = self.root / sequence / "timestamps.txt"
            if not path.is_file():
                raise EventDCError("sequence has no timestamps.txt", path)
            self._timestamps[sequence] = read_timestamps(path)
        return self._timestamps[sequence]

    def calib(self, sequence: str) -> dict:
        if sequence not in self._calib:
            self._calib[sequence] = read_calib(self.root / sequence / "calib.yaml", self._synth_sweep)
        return self._calib[sequence]

    def _synth_sweep(self) -> dict | None:
        """The sweep of an engine dataset written before calib.yaml carried it, from its synth.yaml."""
        path = self.root / "synth.yaml"
        if not path.is_file():
            return None
        cfg = (read_yaml(path) or {}).get("config") or {}
        if "lidar_rate_hz" not in cfg:
            return None
        return {"rate_hz": cfg["lidar_rate_hz"], "latency_us": cfg["lidar_latency_us"]}

    def events_file(self, sequence: str) -> DsecEventFile:
        return DsecEventFile(self.root / sequence / "events.h5")

    def read_sample(self, ref: SampleRef, events: DsecEventFile | None = None,
                    point_times: bool = False, lidar_motion: bool = False) -> dict[str, Any]:
        """Raw sample: numpy images (metres for depth), the event window as an EventStream, K, and,
        with ``point_times`` and a calibration with a ``lidar_sweep``, ``sparse_time`` (each point's
        capture instant, s relative to the image). On request only: it costs about a tenth of a
        sample's reading, and only eventdc-tiny's deskew reads it (without it, that model leaves the
        points where they were measured). With ``lidar_motion``, ``lidar_motion`` H x W x 2
        (px; 0 where there is no point): each point's image motion from its capture to the image
        instant, a training target that only the data engine records."""
        d = self.root / ref.sequence
        name = frame_name(ref.index) + ".png"
        stamps = self.timestamps(ref.sequence)
        if ref.index not in stamps:
            raise EventDCError(f"sample {ref.key} is not in timestamps.txt", d / "timestamps.txt")
        t_us = stamps[ref.index]
        rgb = read_rgb(d / "rgb" / name)
        sparse, gt = read_depth(d / "sparse" / name), read_depth(d / "gt" / name)
        for label, img in (("sparse", sparse), ("gt", gt)):
            if img.shape != rgb.shape[:2]:
                raise EventDCError(f"{label} is {img.shape[1]}x{img.shape[0]} but rgb is "
                                   f"{rgb.shape[1]}x{rgb.shape[0]}", d / label / name)
        motion = read_mask(d / "motion" / name) if (d / "motion" / name).is_file() else None
        if motion is not None and motion.shape != rgb.shape[:2]:
            raise EventDCError(f"motion mask is {motion.shape[1]}x{motion.shape[0]} but rgb is "
                               f"{rgb.shape[1]}x{rgb.shape[0]}", d / "motion" / name)
        motion_of_points = None
        if lidar_motion:
            path = d / "lidar_motion" / name
            if not path.is_file():
                raise EventDCError("no lidar_motion for this sample (the data engine writes it since engine "
                                   "version 3; regenerate the dataset, or train without the deskew target)", path)
            motion_of_points, _ = read_flow(path)
            if motion_of_points.shape[:2] != rgb.shape[:2]:
                raise EventDCError(f"lidar_motion is {motion_of_points.shape[1]}x{motion_of_points.shape[0]} but rgb "
                                   f"is {rgb.shape[1]}x{rgb.shape[0]}", path)
            motion_of_points[sparse <= 0] = 0.0
        lo, hi = self.meta["event_window_us"]
        own = events is None  # (not `events or ...`: a file with no events has len 0 and is falsy)
        if own:
            events = self.events_file(ref.sequence)
        try:
            if (events.width, events.height) != (rgb.shape[1], rgb.shape[0]):
                raise EventDCError(f"events are from a {events.width}x{events.height} sensor but the images are "
                                   f"{rgb.shape[1]}x{rgb.shape[0]}", events.path)
            window = events.slice_time(t_us + int(lo), t_us + int(hi))
        finally:
            if own:
                events.close()
        calib = self.calib(ref.sequence)
        sample = {"rgb": rgb, "sparse": sparse, "gt": gt, "motion": motion, "events": window,
                  "event_window_us": (t_us + int(lo), t_us + int(hi)),
                  "K": calib["K"].copy(), "timestamp_us": t_us, "sequence": ref.sequence, "index": ref.index}
        times = point_times_of(sparse, calib) if point_times else None
        if times is not None:
            sample["sparse_time"] = times
        if motion_of_points is not None:
            sample["lidar_motion"] = motion_of_points
        return sample
