"""Whole-file event tools behind ``eventdc events``: summary, conversion, rendering, simulation."""

from __future__ import annotations

import os
from pathlib import Path

from eventdc.errors import EventDCError


def event_summary(path: str | os.PathLike, fmt: str | None = None) -> dict:
    """Count, time range (µs), resolution, rate, polarity share and external triggers of a file,
    read chunk by chunk (any size)."""
    from eventdc.events.formats import detect_format, iter_events, read_triggers

    fmt = fmt or detect_format(path)
    count, t_first, t_last, width, height, positive = 0, None, None, None, None, 0
    for chunk in iter_events(path, fmt):
        width, height = chunk.width, chunk.height
        if len(chunk):
            t_first = int(chunk.t[0]) if t_first is None else t_first
            t_last = int(chunk.t[-1])
            count += len(chunk)
            positive += int((chunk.p > 0).sum())
    duration = (t_last - t_first) if count else 0
    return {"file": str(path), "format": fmt, "count": count, "t_first_us": t_first, "t_last_us": t_last,
            "duration_us": duration, "width": width, "height": height,
            "rate_mev_s": (count / duration) if duration else None,
            "positive_fraction": (positive / count) if count else None,
            "triggers": read_triggers(path, fmt).summary()}


def convert_events(src: str | os.PathLike, dst: str | os.PathLike, fmt: str | None = None,
                   progress: bool = True) -> int:
    """``src`` (any supported format) as a DSEC-layout .h5 file ``dst``, chunk by chunk; returns the
    event count. A failure leaves no ``dst``; a file without events is refused."""
    from tqdm import tqdm

    from eventdc.events.formats import DsecWriter, iter_events

    writer = None
    total = 0
    try:
        for chunk in tqdm(iter_events(src, fmt), desc="convert", unit=" chunks", disable=not progress):
            writer = writer or DsecWriter(dst, chunk.width, chunk.height)
            writer.write(chunk)
            total += len(chunk)
    except BaseException:
        if writer:
            writer.abort()
        raise
    if writer is None:
        raise EventDCError("no events to convert", src)
    writer.close()
    return total


def render_events(src: str | os.PathLike, out: str | os.PathLike, window_ms: float = 10.0,
                  start_us: int | None = None, fps: float | None = None, fmt: str | None = None) -> str:
    """Red (ON) / blue (OFF) frames of ``window_ms`` from ``start_us`` (absolute µs; default: the first
    event): one .png, or an .mp4/.avi of every window at ``fps`` (default real time). Returns what
    was written ("N events" or "N frames")."""
    from eventdc.events.formats import read_events
    from eventdc.io import write_rgb
    from eventdc.viz import event_frame_image

    out = Path(out)
    events = read_events(src, fmt)
    if len(events) == 0:
        raise EventDCError("no events to render", src)
    window = int(window_ms * 1000)
    if window <= 0:
        raise EventDCError(f"argument --window-ms: must be at least 0.001 (1 µs), got {window_ms}")
    start = int(events.t[0]) if start_us is None else start_us
    if out.suffix.lower() != ".png":
        return f"{_write_video(events, out, start, window, fps or 1000.0 / window_ms)} frames"
    sl = events.slice_time(start, start + window)
    if len(sl) == 0:
        raise EventDCError(f"no events in [{start}, {start + window}) us (the file's events span "
                           f"[{int(events.t[0])}, {int(events.t[-1])}] us)", src)
    write_rgb(out, event_frame_image(sl))
    return f"{len(sl)} events"


def _write_video(events, out: Path, start: int, window: int, fps: float) -> int:
    """Every ``window`` µs from ``start`` as one frame of an .mp4 (mp4v) or .avi (MJPG), atomically."""
    import cv2

    from eventdc.io import atomic_path
    from eventdc.viz import event_frame_image

    with atomic_path(out) as tmp:
        fourcc = cv2.VideoWriter_fourcc(*("mp4v" if out.suffix.lower() == ".mp4" else "MJPG"))
        video = cv2.VideoWriter(str(tmp), fourcc, fps, (events.width, events.height))
        frames = 0
        for t in range(start, int(events.t[-1]) + 1, window):
            video.write(cv2.cvtColor(event_frame_image(events.slice_time(t, t + window)), cv2.COLOR_RGB2BGR))
            frames += 1
        video.release()
    return frames


def simulate_events(frames, stamps, out: str | os.PathLike, config, *, seed: int = 0, interpolate: bool = False,
                    max_px: float = 1.0, progress: bool = True) -> int:
    """Events of ``frames`` (T x H x W linear intensity in [0, 1]) at ``stamps`` (µs) by the
    simulator ``config``, written as a DSEC-layout .h5 ``out``; ``interpolate``: DIS-flow frames in
    between so that nothing moves more than ``max_px``. Returns the event count."""
    import numpy as np
    from tqdm import tqdm

    from eventdc.events.formats import DsecWriter
    from eventdc.events.interpolate import interpolate_frames
    from eventdc.events.simulator import EventSimulator

    _, H, W = frames.shape
    sim = EventSimulator(H, W, config, seed=seed)
    samples = interpolate_frames(frames, stamps, max_px=max_px) if interpolate else zip(frames, stamps)
    total = 0
    with DsecWriter(out, W, H) as writer:
        for frame, t in tqdm(samples, desc="simulate", unit=" samples", disable=not progress):
            chunk = sim.step(np.clip(frame, 0, 1), int(t))
            writer.write(chunk)
            total += len(chunk)
    return total
