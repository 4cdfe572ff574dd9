"""Frames for the event simulator: a PNG folder, a video or a ``.npy`` array, with their times.

A frame list (``timestamps``) has one line per frame, ``TIME [PATH]``; ``#`` starts a comment.

- ``TIME`` is in microseconds, or in seconds when written with a decimal point or an exponent (the
  Event Camera Dataset's ``images.txt``: ``0.038766001 images/frame_00000001.png``); ``unit``
  overrides the guess (``s``, ``ms`` or ``us``). Times must increase.
- ``PATH`` (optional, for a folder of frames) names the frame, relative to the frames folder or to
  the list's own folder (the Event Camera Dataset's paths are relative to the dataset folder).
  Without paths the list gives one time per PNG of the folder, in name order.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from eventdc.errors import EventDCError

UNITS_US = {"s": 1_000_000, "ms": 1_000, "us": 1}


def read_frame_list(path: str | os.PathLike, unit: str = "auto") -> tuple[list[int], list[str | None], str]:
    """``(times in µs, paths or None per line, the unit used)`` from a frame list (module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise EventDCError("frame list (--timestamps) not found", path)
    if unit not in ("auto", *UNITS_US):
        raise EventDCError(f"unknown time unit {unit!r} (choose from auto, {', '.join(UNITS_US)})")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise EventDCError(f"not a readable text file ({exc})", path) from None
    rows: list[tuple[int, str, str | None]] = []
    for n, line in enumerate(text.splitlines(), 1):
        parts = line.split("#", 1)[0].split()
        if not parts:
            continue
        if len(parts) > 2:
            raise EventDCError(f"line {n}: expected 'TIME [PATH]', got {line.strip()!r}", path)
        rows.append((n, parts[0], parts[1] if len(parts) > 1 else None))
    if not rows:
        raise EventDCError("frame list has no lines", path)
    if unit == "auto":
        unit = "s" if any(("." in t) or ("e" in t.lower()) for _, t, _ in rows) else "us"
    unit_text = {"s": "seconds", "ms": "milliseconds", "us": "µs"}[unit]
    why = " (seconds: the times have a decimal point)" if unit == "s" else ""
    stamps: list[int] = []
    for n, t, _ in rows:
        try:
            value = int(t) * UNITS_US[unit] if t.lstrip("+-").isdigit() else round(float(t) * UNITS_US[unit])
        except (ValueError, OverflowError):
            raise EventDCError(f"line {n}: {t!r} is not a time in {unit_text}", path) from None
        if stamps and value <= stamps[-1]:
            raise EventDCError(f"line {n}: time {t} {unit_text}{why} = {value} µs is not after the line "
                               f"before ({stamps[-1]} µs): frame times must increase", path)
        stamps.append(value)
    names = [name for _, _, name in rows]
    if any(names) and not all(names):
        n = next(n for n, _, name in rows if name is None)
        raise EventDCError(f"line {n}: no frame path, though other lines have one", path)
    return stamps, names, unit


def _frame_paths(folder: Path, names: list[str], listing: Path) -> list[Path]:
    """Each listed name, relative to the frames folder or to the list's folder (first that exists)."""
    out = []
    for name in names:
        for base in (folder, listing.parent):
            if (base / name).is_file():
                out.append(base / name)
                break
        else:
            raise EventDCError(f"frame {name!r} not found in {folder} or {listing.parent}", listing)
    return out


def _read_image(path: Path) -> np.ndarray:
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise EventDCError("unreadable image", path)
    if img.ndim == 3:
        img = cv2.cvtColor(img[..., :3], cv2.COLOR_BGR2GRAY)
    return img.astype(np.float32) / (65535.0 if img.dtype == np.uint16 else 255.0)


def _read_npy(path: Path) -> np.ndarray:
    with open(path, "rb") as f:
        if f.read(6) != b"\x93NUMPY":
            raise EventDCError("not a .npy file (no NUMPY header)", path)
    try:
        frames = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        reason = (str(exc).splitlines() or [type(exc).__name__])[0][:120]
        raise EventDCError(f"not a readable .npy file ({reason})", path) from None
    if not isinstance(frames, np.ndarray) or frames.dtype.kind not in "biuf":
        raise EventDCError(f"expected a numeric T x H x W array, got dtype {getattr(frames, 'dtype', '?')}", path)
    if frames.ndim != 3 or frames.shape[0] == 0:
        raise EventDCError(f"expected a T x H x W array with T >= 1, got shape {frames.shape}", path)
    return frames.astype(np.float32)


def _read_video(path: Path) -> tuple[np.ndarray, float]:
    import cv2

    cap = cv2.VideoCapture(str(path))
    imgs = []
    while True:
        ok, img = cap.read()
        if not ok:
            break
        imgs.append(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY).astype(np.float32) / 255.0)
    fps = cap.get(cv2.CAP_PROP_FPS)
    cap.release()
    if not imgs:
        raise EventDCError("not a readable video", path)
    return np.stack(imgs), fps


def load_frames(path: str | os.PathLike, timestamps: str | os.PathLike | None = None, fps: float = 0.0,
                unit: str = "auto") -> tuple[np.ndarray, np.ndarray]:
    """Frames (T x H x W float32, linear intensity in [0, 1]) and their times (int64 µs).

    ``path`` is a folder of PNGs (8 or 16 bit, grey or colour, read as grey), a video, or a
    T x H x W ``.npy``. ``timestamps`` is a frame list (module docstring); without one the frames
    are ``fps`` apart (default: the video's rate, else 30 Hz).
    """
    path_p = Path(path)
    if not path_p.exists():
        raise EventDCError("not found", path)
    stamps: list[int] | None = None
    names: list[str | None] = []
    if timestamps:
        stamps, names, _ = read_frame_list(timestamps, unit)
    if path_p.suffix.lower() == ".npy":
        frames = _read_npy(path_p)
    elif path_p.is_dir():
        if any(names):
            files = _frame_paths(path_p, names, Path(timestamps))
        else:
            files = sorted(p for p in path_p.iterdir() if p.suffix.lower() == ".png")
        if not files:
            raise EventDCError("no PNG frames", path)
        imgs = []
        for file in files:
            img = _read_image(file)
            if imgs and img.shape != imgs[0].shape:
                raise EventDCError(f"frame is {img.shape[1]}x{img.shape[0]} but the first frame ({files[0].name}) "
                                   f"is {imgs[0].shape[1]}x{imgs[0].shape[0]}: all frames must have one size", file)
            imgs.append(img)
        frames = np.stack(imgs)
    else:
        frames, video_fps = _read_video(path_p)
        fps = fps or video_fps
    if not np.isfinite(frames).all():
        raise EventDCError("frames contain NaN or infinite values", path)
    if frames.min() < 0 or frames.max() > 1:
        raise EventDCError(f"frames must be linear intensity in [0, 1], got [{frames.min()}, {frames.max()}]", path)
    if stamps is None:
        rate = fps or 30.0
        stamps = [int(round(i * 1e6 / rate)) for i in range(len(frames))]
    if len(stamps) != len(frames):
        raise EventDCError(f"{len(stamps)} timestamps for {len(frames)} frames", timestamps or path)
    return frames, np.asarray(stamps, dtype=np.int64)
