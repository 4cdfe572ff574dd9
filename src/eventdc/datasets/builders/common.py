"""What every builder shares: per-sample event windows that survive a kill, resume checks, and
the final merge of a sequence into the dataset (splits and ``meta.yaml``).

A builder writes each sample's event window to ``SEQ/.event_windows/`` (atomically, before the
sample's images), then the sample itself through :class:`SequenceWriter` (whose timestamps line
marks it complete). When every sample of a sequence is done the windows are merged, in time
order and without double-counting overlaps, into ``SEQ/events.h5``, and the folder is removed.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np

from eventdc.datasets.layout import SPLITS, DatasetWriter, SequenceWriter, frame_name
from eventdc.errors import EventDCError
from eventdc.events.formats.text import iter_npz, write_npz
from eventdc.events.stream import EventStream
from eventdc.io import read_yaml, remove_stale_temps, write_yaml

WINDOWS_DIR = ".event_windows"
BUILD_FILE = ".build.yaml"


class EventWindowStore:
    """Event windows of one sequence, one npz per sample, named ``NNNNNN_T0_T1.npz``."""

    def __init__(self, sequence_dir: Path):
        self.dir = Path(sequence_dir) / WINDOWS_DIR
        self._saved = {e[0] for e in self.entries()}  # one listing, not one per lookup

    def save(self, index: int, t0_us: int, t1_us: int, events: EventStream) -> None:
        write_npz(self.dir / f"{frame_name(index)}_{int(t0_us)}_{int(t1_us)}.npz", events)
        self._saved.add(int(index))

    def entries(self) -> list[tuple[int, int, int, Path]]:
        out = []
        for p in self.dir.glob("*.npz") if self.dir.is_dir() else ():
            try:
                i, t0, t1 = (int(v) for v in p.stem.split("_"))
            except ValueError:
                continue  # a temp file of an interrupted write
            out.append((i, t0, t1, p))
        return sorted(out, key=lambda e: (e[1], e[0]))

    def has(self, index: int) -> bool:
        return int(index) in self._saved

    def merged(self, width: int, height: int):
        """Time-ordered chunks; where windows overlap, the later one starts at the earlier's end."""
        yield EventStream.empty(width, height)
        done_until = None
        for _, t0, t1, path in self.entries():
            chunk = next(iter_npz(path, width=width, height=height))
            if done_until is not None and t0 < done_until:
                chunk = chunk.slice_time(done_until, max(t1, done_until))
            done_until = t1 if done_until is None else max(done_until, t1)
            if len(chunk):
                yield chunk

    def finish(self, writer: SequenceWriter, width: int, height: int) -> None:
        writer.write_events(self.merged(width, height), width, height)
        shutil.rmtree(self.dir, ignore_errors=True)
        self._saved.clear()


def sequence_done(writer: SequenceWriter) -> bool:
    """A sequence is final once its windows were merged into events.h5 (the window folder is gone)."""
    return (writer.dir / "events.h5").is_file() and not (writer.dir / WINDOWS_DIR).exists()


def check_resume(sequence_dir: Path, params: dict) -> None:
    """Refuse to resume a sequence that was started with other parameters (it would mix two builds);
    on a resume, delete the temporary files a killed run left in it."""
    path = Path(sequence_dir) / BUILD_FILE
    if path.is_file():
        remove_stale_temps(sequence_dir)
        old = read_yaml(path)
        if old != params:
            diff = sorted(k for k in set(old or {}) | set(params) if (old or {}).get(k) != params.get(k))
            raise EventDCError(f"this sequence was started with other parameters ({', '.join(diff)} differ); "
                               "use another --out or delete the folder", path)
    else:
        write_yaml(path, params)


def finish_dataset(out: str | os.PathLike, meta: dict, sequence: str, split: str, keys: list[str]) -> None:
    """Add a finished sequence to the dataset: merge its samples into ``split`` and its generator
    parameters into ``meta.yaml`` (written last). Several builds may share one output folder if
    their image size and event window agree."""
    out = Path(out)
    if split not in SPLITS:
        raise EventDCError(f"unknown split {split!r} (choose from {', '.join(SPLITS)})")
    meta_path = out / "meta.yaml"
    if meta_path.is_file():
        old = read_yaml(meta_path) or {}
        for key in ("width", "height", "event_window_us"):
            if old.get(key) != meta.get(key):
                raise EventDCError(f"the dataset has {key}={old.get(key)}, this build {meta.get(key)}; "
                                   "build into another folder", meta_path)
        meta = {**old, "generator": {**(old.get("generator") or {}), **meta["generator"]},
                "sensors": {**(old.get("sensors") or {}), **meta.get("sensors", {})}}
    writer = DatasetWriter(out, meta)
    splits = {}
    for name in SPLITS:
        path = out / "splits" / f"{name}.txt"
        lines = path.read_text().split() if path.is_file() else []
        if name == split:
            lines = [ln for ln in lines if not ln.startswith(sequence + "/")] + keys
        else:
            lines = [ln for ln in lines if not ln.startswith(sequence + "/")]
        if lines or name == split or path.is_file():
            splits[name] = lines
    writer.write_splits(splits)
    writer.finish()


def frame_keys(sequence: str, indices) -> list[str]:
    return [f"{sequence}/{frame_name(i)}" for i in sorted(indices)]


def srgb_to_linear(rgb_u8: np.ndarray) -> np.ndarray:
    """8-bit sRGB -> linear float32 in [0, 1] (IEC 61966-2-1)."""
    c = rgb_u8.astype(np.float32) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).astype(np.float32)


def linear_to_srgb(linear: np.ndarray) -> np.ndarray:
    """Linear [0, 1] -> 8-bit sRGB."""
    c = np.clip(linear, 0.0, 1.0)
    s = np.where(c <= 0.0031308, c * 12.92, 1.055 * np.power(c, 1 / 2.4) - 0.055)
    return np.clip(np.round(s * 255.0), 0, 255).astype(np.uint8)


def luminance(linear_rgb: np.ndarray) -> np.ndarray:
    """Rec. 709 luminance of linear RGB (what a monochrome event pixel integrates, roughly)."""
    return (linear_rgb[..., 0] * 0.2126 + linear_rgb[..., 1] * 0.7152 + linear_rgb[..., 2] * 0.0722).astype(np.float32)
