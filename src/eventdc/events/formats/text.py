"""Event Camera Dataset text (``t x y p`` per line, t in seconds, p in {0, 1}) and npz files.

The writer adds a ``# width W height H`` comment so the sensor size survives a round trip; the
reader also accepts files without it (pass the size, or it is taken from the data's extent).
"""

from __future__ import annotations

import itertools
import os
from pathlib import Path
from typing import Iterator

import numpy as np

from eventdc.errors import EventDCError
from eventdc.events.stream import EventStream, check_events
from eventdc.io import atomic_path


def _text_size_header(path: Path) -> tuple[int | None, int | None]:
    with open(path, "r", errors="replace") as f:
        first = f.readline()
    parts = first.lstrip("#").split()
    if first.startswith("#") and "width" in parts and "height" in parts:
        return int(parts[parts.index("width") + 1]), int(parts[parts.index("height") + 1])
    return None, None


def _parse_lines(lines: list[str], path: Path, first_line: int) -> np.ndarray:
    try:
        rows = np.loadtxt(lines, dtype=np.float64, ndmin=2, comments="#")
    except ValueError as exc:
        raise EventDCError(f"bad event line near line {first_line} ({exc}); expected 't x y p'", path) from None
    if rows.size and rows.shape[1] != 4:
        raise EventDCError(f"expected 4 columns 't x y p' near line {first_line}, got {rows.shape[1]}", path)
    return rows.reshape(-1, 4)


def iter_text(path: str | os.PathLike, chunk_events: int = 1 << 20, width: int | None = None,
              height: int | None = None) -> Iterator[EventStream]:
    path = Path(path)
    hw, hh = _text_size_header(path)
    width, height = width or hw, height or hh
    if width is None or height is None:  # no size anywhere: one pass to find the extent
        xmax = ymax = 0
        for rows in _text_chunks(path, chunk_events):
            if len(rows):
                xmax, ymax = max(xmax, int(rows[:, 1].max())), max(ymax, int(rows[:, 2].max()))
        width, height = width or xmax + 1, height or ymax + 1
    for rows in _text_chunks(path, chunk_events):
        t = np.round(rows[:, 0] * 1e6).astype(np.int64)
        x, y = rows[:, 1].astype(np.int64), rows[:, 2].astype(np.int64)
        check_events(x, y, t, width, height, str(path))
        yield EventStream(x, y, t, np.where(rows[:, 3] > 0, 1, -1), width, height)


def _text_chunks(path: Path, chunk_events: int) -> Iterator[np.ndarray]:
    with open(path, "r", errors="replace") as f:
        line_no = 1
        while True:
            lines = list(itertools.islice(f, chunk_events))
            if not lines:
                break
            yield _parse_lines(lines, path, line_no)
            line_no += len(lines)


def write_text_events(path: str | os.PathLike, events: EventStream) -> None:
    """Write Event Camera Dataset text: ``t[s] x y p[0/1]`` with 9 decimals (exact to 1 us)."""
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        f.write(f"# width {events.width} height {events.height}\n")
        rows = np.column_stack([events.t / 1e6, events.x, events.y, (events.p > 0).astype(np.int64)])
        np.savetxt(f, rows, fmt=["%.9f", "%d", "%d", "%d"])


def iter_npz(path: str | os.PathLike, chunk_events: int = 1 << 22, width: int | None = None,
             height: int | None = None) -> Iterator[EventStream]:
    path = Path(path)
    try:
        data = np.load(path)
    except Exception as exc:
        raise EventDCError(f"not a readable npz file ({exc})", path) from None
    missing = [k for k in ("x", "y", "t", "p") if k not in data]
    if missing:
        raise EventDCError(f"npz lacks arrays {missing} (needs x, y, t [us], p)", path)
    x, y, t, p = (data[k] for k in ("x", "y", "t", "p"))
    width = width or (int(data["width"]) if "width" in data else int(x.max()) + 1 if len(x) else 1)
    height = height or (int(data["height"]) if "height" in data else int(y.max()) + 1 if len(y) else 1)
    for i in range(0, max(len(t), 1), chunk_events):
        sl = slice(i, i + chunk_events)
        yield EventStream.from_arrays(x[sl], y[sl], t[sl], p[sl], width, height, source=str(path))


def write_npz(path: str | os.PathLike, events: EventStream) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, x=events.x, y=events.y, t=events.t, p=events.p,
                                width=events.width, height=events.height)
