"""MVSEC HDF5 events: ``davis/{left,right}/events``, float64 N x 4 rows of (x, y, t [s], p [-1/+1])."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterator

import h5py
import numpy as np

from eventdc.errors import EventDCError
from eventdc.events.formats._corrupt import h5_errors
from eventdc.events.formats.text import check_float_rows
from eventdc.events.stream import EventStream, check_events

MVSEC_SIZE = (346, 260)


def is_mvsec(h5: h5py.File) -> bool:
    return "davis" in h5 and any(f"davis/{c}/events" in h5 for c in ("left", "right"))


def iter_mvsec(path: str | os.PathLike, chunk_events: int = 1 << 22, camera: str = "left",
               width: int = MVSEC_SIZE[0], height: int = MVSEC_SIZE[1]) -> Iterator[EventStream]:
    path = Path(path)
    try:
        h5 = h5py.File(path, "r")
    except OSError:
        raise EventDCError("not a readable HDF5 file", path) from None
    with h5, h5_errors(path):
        key = f"davis/{camera}/events"
        if key not in h5:
            raise EventDCError(f"no {key} dataset (is this an MVSEC data file?)", path)
        ds = h5[key]
        if not isinstance(ds, h5py.Dataset) or ds.ndim != 2 or ds.shape[1] != 4 or ds.dtype.kind not in "iuf":
            raise EventDCError(f"{key} must be N x 4 numbers (x, y, t, p), got {getattr(ds, 'dtype', type(ds).__name__)} {getattr(ds, 'shape', '')}", path)
        for i in range(0, max(len(ds), 1), chunk_events):
            rows = ds[i:i + chunk_events].astype(np.float64)
            check_float_rows(rows, "xytp", path, 2, lambda k: f"{key} row {i + k}")
            x, y = rows[:, 0].astype(np.int64), rows[:, 1].astype(np.int64)
            t = np.round(rows[:, 2] * 1e6).astype(np.int64)
            check_events(x, y, t, width, height, str(path))
            yield EventStream(x, y, t, np.where(rows[:, 3] > 0, 1, -1), width, height)
