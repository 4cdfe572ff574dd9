"""DSEC-layout HDF5 events: the storage format of this project.

Datasets ``events/{x,y,t,p}`` (uint16, uint16, uint32 us relative to ``t_offset``, uint8 0/1),
``ms_to_idx`` (uint64; ``ms_to_idx[ms]`` is the first event with ``t >= ms*1000``) and ``t_offset``
(int64 us). All compressed with Blosc-zstd through hdf5plugin. This project adds root attributes
``width`` and ``height``; files without them (original DSEC) default to 640x480.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterator

import h5py
import hdf5plugin
import numpy as np

from eventdc.errors import EventDCError
from eventdc.events.formats._corrupt import h5_errors
from eventdc.events.stream import EventStream, check_events
from eventdc.io import atomic_path

DSEC_SIZE = (640, 480)
_COLUMNS = {"x": np.uint16, "y": np.uint16, "t": np.uint32, "p": np.uint8}
_CHUNK = 1 << 16


def _compression() -> dict:
    return dict(hdf5plugin.Blosc(cname="zstd", clevel=5, shuffle=hdf5plugin.Blosc.SHUFFLE))


class DsecWriter:
    """Append event chunks to a DSEC-layout h5 file; the file appears (atomically) on ``close``.

    >>> with DsecWriter("events.h5", 640, 480) as w:
    ...     for chunk in chunks:
    ...         w.write(chunk)
    """

    def __init__(self, path: str | os.PathLike, width: int, height: int, t_offset: int | None = None):
        self.path = Path(path)
        self.width, self.height = int(width), int(height)
        self.t_offset = t_offset
        self._atomic = atomic_path(self.path)
        self._tmp = self._atomic.__enter__()
        self._h5 = h5py.File(self._tmp, "w")
        self._events = self._h5.create_group("events")
        for name, dtype in _COLUMNS.items():
            self._events.create_dataset(name, shape=(0,), maxshape=(None,), dtype=dtype,
                                        chunks=(_CHUNK,), **_compression())
        self._ms_to_idx: list[np.ndarray] = []
        self._next_ms = 0
        self._count = 0
        self._last_t: int | None = None

    def write(self, events: EventStream) -> None:
        if (events.width, events.height) != (self.width, self.height):
            raise EventDCError(f"chunk is from a {events.width}x{events.height} sensor, file is "
                               f"{self.width}x{self.height}", self.path)
        n = len(events)
        if n == 0:
            return
        if self.t_offset is None:
            self.t_offset = int(events.t[0])
        if self._last_t is not None and events.t[0] < self._last_t:
            raise EventDCError(f"chunks must be written in time order ({self._last_t} -> {int(events.t[0])} us)",
                               self.path)
        rel = events.t - self.t_offset
        if rel[0] < 0 or rel[-1] > np.iinfo(np.uint32).max:
            raise EventDCError("event times must lie within [t_offset, t_offset + 71.6 min] "
                               "(DSEC stores 32-bit relative microseconds); split the recording", self.path)
        last_ms = int(rel[-1]) // 1000
        if last_ms >= self._next_ms:
            ms = np.arange(self._next_ms, last_ms + 1, dtype=np.int64) * 1000
            self._ms_to_idx.append(self._count + np.searchsorted(rel, ms, side="left").astype(np.uint64))
            self._next_ms = last_ms + 1
        cols = {"x": events.x, "y": events.y, "t": rel.astype(np.uint32), "p": (events.p > 0).astype(np.uint8)}
        for name, values in cols.items():
            ds = self._events[name]
            ds.resize((self._count + n,))
            ds[self._count:] = values
        self._count += n
        self._last_t = int(events.t[-1])

    def close(self) -> None:
        if self._h5 is None:
            return
        ms = np.concatenate(self._ms_to_idx) if self._ms_to_idx else np.zeros(1, np.uint64)
        self._h5.create_dataset("ms_to_idx", data=ms, **_compression())
        self._h5.create_dataset("t_offset", data=np.int64(self.t_offset or 0))
        self._h5.attrs["width"] = self.width
        self._h5.attrs["height"] = self.height
        self._h5.close()
        self._h5 = None
        self._atomic.__exit__(None, None, None)

    def abort(self) -> None:
        if self._h5 is not None:
            self._h5.close()
            self._h5 = None
            self._atomic.__exit__(RuntimeError, None, None)  # removes the temp file

    def __enter__(self) -> "DsecWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.abort() if exc_type else self.close()


def write_dsec_h5(path: str | os.PathLike, events: EventStream, t_offset: int | None = None) -> None:
    """Write one stream as a DSEC-layout h5 file (atomically)."""
    with DsecWriter(path, events.width, events.height, t_offset) as w:
        w.write(events)


class DsecEventFile:
    """Random access to a DSEC-layout h5: time windows through ``ms_to_idx``, like DSEC's EventSlicer."""

    def __init__(self, path: str | os.PathLike, width: int | None = None, height: int | None = None):
        self.path = Path(path)
        if not self.path.is_file():
            raise EventDCError("file not found", self.path)
        try:
            self._h5 = h5py.File(self.path, "r")
        except OSError as exc:
            raise EventDCError(f"not a readable HDF5 file ({str(exc).split('(')[0].strip()})", self.path) from None
        try:
            with h5_errors(self.path):
                self._check_layout(width, height)
        except EventDCError:
            self._h5.close()
            raise

    def _check_layout(self, width: int | None, height: int | None) -> None:
        missing = [f"events/{c}" for c in _COLUMNS if f"events/{c}" not in self._h5]
        if missing:
            raise EventDCError(f"not a DSEC event file: missing {', '.join(missing)}", self.path)
        ev = self._h5["events"]
        if not all(isinstance(ev[c], h5py.Dataset) for c in _COLUMNS):
            raise EventDCError("not a DSEC event file: events/x, y, t, p must be datasets", self.path)
        self.num_events = len(ev["t"])
        if any(ev[c].ndim != 1 or len(ev[c]) != self.num_events for c in _COLUMNS):
            raise EventDCError("events/x, y, t, p differ in length (or are not 1-D)", self.path)
        self.t_offset = int(self._h5["t_offset"][()]) if "t_offset" in self._h5 else 0
        self.ms_to_idx = self._h5["ms_to_idx"][:].astype(np.int64) if "ms_to_idx" in self._h5 else None
        if self.ms_to_idx is not None and len(self.ms_to_idx) and (
                np.any(np.diff(self.ms_to_idx) < 0) or self.ms_to_idx[0] < 0 or self.ms_to_idx[-1] > self.num_events):
            raise EventDCError(f"ms_to_idx is corrupt (it must rise from 0 to at most {self.num_events} events)",
                               self.path)
        self.width = int(width or self._h5.attrs.get("width", DSEC_SIZE[0]))
        self.height = int(height or self._h5.attrs.get("height", DSEC_SIZE[1]))

    def close(self) -> None:
        self._h5.close()

    def __enter__(self) -> "DsecEventFile":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __len__(self) -> int:
        return self.num_events

    def _read(self, i: int, j: int) -> EventStream:
        with h5_errors(self.path, f"cannot read events {i}..{j} (corrupt, or hdf5plugin missing)"):
            ev = self._h5["events"]
            x, y, t, p = (ev[c][i:j] for c in ("x", "y", "t", "p"))
        t = t.astype(np.int64) + self.t_offset
        check_events(x, y, t, self.width, self.height, str(self.path))
        return EventStream(x, y, t, np.where(p > 0, 1, -1), self.width, self.height)

    def index_range(self, t_start_us: int, t_end_us: int) -> tuple[int, int]:
        """[i, j) of events with t_start <= t < t_end (absolute us), reading only the needed ms."""
        rel0, rel1 = t_start_us - self.t_offset, t_end_us - self.t_offset
        lo, hi = 0, self.num_events
        if self.ms_to_idx is not None and len(self.ms_to_idx):
            last = len(self.ms_to_idx) - 1
            ms0, ms1 = rel0 // 1000, -(-rel1 // 1000)
            lo = int(self.ms_to_idx[min(max(ms0, 0), last)]) if ms0 <= last else self.num_events
            hi = int(self.ms_to_idx[ms1]) if 0 <= ms1 <= last else (self.num_events if ms1 > last else 0)
            hi = max(hi, lo)
        with h5_errors(self.path):
            t = self._h5["events/t"][lo:hi].astype(np.int64)
        i = lo + int(np.searchsorted(t, rel0, side="left"))
        j = lo + int(np.searchsorted(t, rel1, side="left"))
        return i, max(i, j)

    def slice_time(self, t_start_us: int, t_end_us: int) -> EventStream:
        return self._read(*self.index_range(t_start_us, t_end_us))

    def read_all(self) -> EventStream:
        return self._read(0, self.num_events)

    def chunks(self, chunk_events: int = 1 << 22) -> Iterator[EventStream]:
        for i in range(0, max(self.num_events, 1), chunk_events):
            yield self._read(i, min(i + chunk_events, self.num_events))


def iter_dsec(path: str | os.PathLike, chunk_events: int = 1 << 22, width: int | None = None,
              height: int | None = None) -> Iterator[EventStream]:
    with DsecEventFile(path, width, height) as f:
        yield from f.chunks(chunk_events)
