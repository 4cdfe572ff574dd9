"""Event Camera Dataset text (``t x y p`` per line, t in seconds, p in {0, 1}) and npz files.

The writer adds a ``# width W height H`` comment so the sensor size survives a round trip; the
reader also accepts files without it (pass the size, or it is taken from the data's extent).
"""

from __future__ import annotations

import itertools
import os
import warnings
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from eventdc.errors import EventDCError
from eventdc.events.stream import EventStream, check_events
from eventdc.io import atomic_path


def _text_size_header(path: Path) -> tuple[int | None, int | None]:
    with open(path, "r", errors="replace") as f:
        first = f.readline()
    parts = first.lstrip("#").split()
    if first.startswith("#") and "width" in parts and "height" in parts:
        try:
            return int(parts[parts.index("width") + 1]), int(parts[parts.index("height") + 1])
        except (IndexError, ValueError):
            raise EventDCError(f"bad size line {first.strip()!r}; expected '# width W height H'", path) from None
    return None, None


def check_float_rows(rows: np.ndarray, columns: str, path: Path, time_column: int,
                     where: Callable[[int], str]) -> None:
    """Refuse non-finite values, pixel coordinates that are fractional or outside [0, 65535], and
    times (seconds) beyond 64-bit microseconds in float event rows. ``columns`` names the columns
    ("txyp"); ``where(i)`` locates row ``i`` in the file for the message."""
    bad = ~np.isfinite(rows)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise EventDCError(f"{where(i)}: {columns[j]} is {rows[i, j]} (not a finite number)", path)
    for j, name in enumerate(columns):
        if name in "xy":
            col = rows[:, j]
            bad = (col != np.floor(col)) | (col < 0) | (col > 65535)
            if bad.any():
                i = int(np.argmax(bad))
                raise EventDCError(f"{where(i)}: {name}={col[i]} is not a pixel index in [0, 65535]", path)
    t = np.abs(rows[:, time_column])
    if len(t) and t.max() >= 9e12:  # 9e12 s is about the int64 limit in microseconds
        i = int(np.argmax(t))
        raise EventDCError(f"{where(i)}: t={rows[i, time_column]} s is out of range", path)


def _parse_lines(lines: list[str], path: Path, first_line: int) -> np.ndarray:
    try:
        with warnings.catch_warnings():  # a chunk of comments only (an empty recording) is no problem
            warnings.filterwarnings("ignore", "loadtxt: input contained no data")
            rows = np.loadtxt(lines, dtype=np.float64, ndmin=2, comments="#")
    except ValueError as exc:
        raise EventDCError(f"bad event line near line {first_line} ({exc}); expected 't x y p'", path) from None
    if rows.size and rows.shape[1] != 4:
        raise EventDCError(f"expected 4 columns 't x y p' near line {first_line}, got {rows.shape[1]}", path)
    rows = rows.reshape(-1, 4)
    check_float_rows(rows, "txyp", path, 0, lambda i: f"near line {first_line + i}")
    return rows


def iter_text(path: str | os.PathLike, chunk_events: int = 1 << 20, width: int | None = None,
              height: int | None = None) -> Iterator[EventStream]:
    path = Path(path)
    hw, hh = _text_size_header(path)
    width, height = width or hw, height or hh
    if path.stat().st_size == 0:
        if width is None or height is None:
            raise EventDCError("empty file: no events, and no size (pass width and height)", path)
        yield EventStream.empty(width, height)
        return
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
    x, y, t, p, size = _load_npz(path)
    width = width or size.get("width") or (int(x.max()) + 1 if len(x) else 1)
    height = height or size.get("height") or (int(y.max()) + 1 if len(y) else 1)
    for i in range(0, max(len(t), 1), chunk_events):
        sl = slice(i, i + chunk_events)
        yield EventStream.from_arrays(x[sl], y[sl], t[sl], p[sl], width, height, source=str(path))


def _load_npz(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, int]]:
    """The x, y, t, p columns and the stored sensor size of an npz file, checked."""
    try:
        with np.load(path) as data:  # members are read (and unzipped) only when accessed
            missing = [k for k in ("x", "y", "t", "p") if k not in data]
            if missing:
                raise EventDCError(f"npz lacks arrays {missing} (needs x, y, t [us], p)", path)
            cols = [np.asarray(data[k]) for k in ("x", "y", "t", "p")]
            size = {k: np.asarray(data[k]) for k in ("width", "height") if k in data}
    except EventDCError:
        raise
    except Exception as exc:  # zipfile, zlib and numpy each raise their own types on a corrupt file
        raise EventDCError(f"not a readable npz file ({type(exc).__name__}: {exc})", path) from None
    for name, col in zip("xytp", cols):
        if col.ndim != 1 or col.dtype.kind not in "biuf":
            raise EventDCError(f"npz array {name!r} must be a 1-D number array, got {col.dtype} {col.shape}", path)
    if len({len(c) for c in cols}) > 1:
        raise EventDCError("npz arrays x, y, t, p differ in length: " + ", ".join(str(len(c)) for c in cols), path)
    at = lambda i: f"event {i}"  # noqa: E731
    if any(c.dtype.kind == "f" for c in cols):
        check_float_rows(np.column_stack(cols).astype(np.float64) * [1, 1, 1e-6, 1], "xytp", path, 2, at)
    for name, col in zip("xy", cols):
        if len(col) and col.max() > 65535:
            raise EventDCError(f"{at(int(np.argmax(col)))}: {name}={col.max()} is not a pixel index in [0, 65535]",
                               path)
    if cols[2].dtype.kind == "u" and len(cols[2]) and cols[2].max() > np.iinfo(np.int64).max:
        raise EventDCError(f"t={cols[2].max()} us is out of range", path)
    cols[2] = cols[2].astype(np.int64)  # signed, so that a decrease shows in the order check
    for key, value in size.items():
        if value.shape != () or value.dtype.kind not in "iu" or not 0 < int(value) <= 65536:
            raise EventDCError(f"npz {key!r} must be an integer in [1, 65536], got {value!r}", path)
    return *cols, {k: int(v) for k, v in size.items()}


def write_npz(path: str | os.PathLike, events: EventStream) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, x=events.x, y=events.y, t=events.t, p=events.p,
                                width=events.width, height=events.height)
