"""Prophesee RAW (EVT 2.0, EVT 3.0) and DAT readers.

RAW files start with ``%`` header lines, then little-endian words: 32-bit for EVT 2.0, 16-bit for
EVT 3.0. Both encode time incrementally (a "time high" word, then events carrying the low bits), so
the decoders are stateful and the state is carried across chunks: files larger than memory are read
in pieces.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numba
import numpy as np

from eventdc.errors import EventDCError
from eventdc.events.stream import EventStream, check_events

# Sensor sizes by HAL plugin, for RAW headers that carry no geometry line.
_PLUGIN_SIZES = [
    ("genx320", (320, 320)), ("imx8", (320, 320)), ("gen41", (1280, 720)), ("gen4", (1280, 720)),
    ("imx636", (1280, 720)), ("imx646", (1280, 720)), ("gen31", (640, 480)), ("gen3", (640, 480)),
]
DEFAULT_CHUNK_WORDS = 1 << 22


@dataclass
class RawHeader:
    fields: dict[str, str]
    data_offset: int
    evt_format: str | None  # "2.0", "3.0" or None (DAT)
    width: int | None
    height: int | None


def read_percent_header(path: str | os.PathLike) -> RawHeader:
    """Parse the ``%`` text header shared by RAW and DAT files."""
    path = Path(path)
    fields: dict[str, str] = {}
    lines: list[str] = []
    offset = 0
    with open(path, "rb") as f:
        while True:
            start = f.tell()
            first = f.read(1)
            if first != b"%":
                offset = start
                break
            line = (first + f.readline()).decode("latin-1").rstrip("\r\n")
            lines.append(line)
            body = line[1:].strip()
            if body == "end":
                offset = f.tell()
                break
            key, _, value = body.partition(" ")
            fields[key.lower()] = value.strip()
    if not lines:
        raise EventDCError("no '%' header: not a Prophesee RAW or DAT file", path)
    evt = fields.get("evt")
    width = height = None
    fmt = fields.get("format", "")
    if fmt:
        name, *kv = fmt.split(";")
        evt = evt or {"EVT2": "2.0", "EVT21": "2.1", "EVT3": "3.0"}.get(name.strip().upper())
        opts = dict(item.split("=", 1) for item in kv if "=" in item)
        width, height = _int_or_none(opts.get("width")), _int_or_none(opts.get("height"))
    if width is None and "geometry" in fields:
        m = re.match(r"(\d+)\s*x\s*(\d+)", fields["geometry"])
        if m:
            width, height = int(m.group(1)), int(m.group(2))
    if width is None and "width" in fields:
        width, height = _int_or_none(fields.get("width")), _int_or_none(fields.get("height"))
    if width is None:
        plugin = fields.get("plugin_name", "").lower()
        for key, size in _PLUGIN_SIZES:
            if key in plugin:
                width, height = size
                break
    return RawHeader(fields, offset, evt, width, height)


def _int_or_none(value: str | None) -> int | None:
    try:
        return int(value) if value is not None else None
    except ValueError:
        return None


# -- EVT 2.0 ------------------------------------------------------------------------------------
@numba.njit(cache=True, nogil=True)
def _evt2_decode(words, time_high):
    n = 0
    for w in words:
        kind = w >> 28
        if kind == 0 or kind == 1:
            n += 1
    x = np.empty(n, np.uint16)
    y = np.empty(n, np.uint16)
    t = np.empty(n, np.int64)
    p = np.empty(n, np.int8)
    k = 0
    for w in words:
        kind = w >> 28
        if kind == 0 or kind == 1:
            t[k] = (time_high << 6) | ((w >> 22) & 0x3F)
            x[k] = (w >> 11) & 0x7FF
            y[k] = w & 0x7FF
            p[k] = 1 if kind == 1 else -1
            k += 1
        elif kind == 8:
            time_high = np.int64(w & 0x0FFFFFFF)
    return x, y, t, p, time_high


# -- EVT 3.0 ------------------------------------------------------------------------------------
@numba.njit(cache=True, nogil=True)
def _popcount(v):
    c = 0
    while v:
        v &= v - 1
        c += 1
    return c


@numba.njit(cache=True, nogil=True)
def _evt3_decode(words, state):
    # state (int64[6]): time_high counter, time_low, y, base_x, polarity, last raw time_high (-1 = none).
    # Time is kept monotonic, as the reference decoder does: the time-high counter advances by the
    # (modulo 2^12) step of each TIME_HIGH word, and by one more whenever TIME_LOW goes backwards.
    n = 0
    for w in words:
        kind = w >> 12
        if kind == 2:
            n += 1
        elif kind == 4:
            n += _popcount(w & 0xFFF)
        elif kind == 5:
            n += _popcount(w & 0xFF)
    x = np.empty(n, np.uint16)
    y = np.empty(n, np.uint16)
    t = np.empty(n, np.int64)
    p = np.empty(n, np.int8)
    th, tl, cy, bx, pol, raw_th = state[0], state[1], state[2], state[3], state[4], state[5]
    k = 0
    for w in words:
        kind = w >> 12
        v = np.int64(w & 0xFFF)
        if kind == 0:      # EVT_ADDR_Y
            cy = v & 0x7FF
        elif kind == 2:    # EVT_ADDR_X: one event
            x[k] = v & 0x7FF
            y[k] = cy
            t[k] = (th << 12) | tl
            p[k] = 1 if (v >> 11) else -1
            k += 1
        elif kind == 3:    # VECT_BASE_X
            bx = v & 0x7FF
            pol = v >> 11
        elif kind == 4 or kind == 5:  # VECT_12 / VECT_8: a bitmask of events from base_x
            nbits = 12 if kind == 4 else 8
            ts = (th << 12) | tl
            for i in range(nbits):
                if (v >> i) & 1:
                    x[k] = bx + i
                    y[k] = cy
                    t[k] = ts
                    p[k] = 1 if pol else -1
                    k += 1
            bx += nbits
        elif kind == 6:    # EVT_TIME_LOW
            if v < tl:
                th += 1
            tl = v
        elif kind == 8:    # EVT_TIME_HIGH
            if raw_th < 0:
                th = v
            else:
                th += (v - raw_th) & 0xFFF
            raw_th = v
    state[0], state[1], state[2], state[3], state[4], state[5] = th, tl, cy, bx, pol, raw_th
    return x, y, t, p


class _RawDecoder:
    """Chunked decoder over one RAW file; yields EventStream pieces."""

    def __init__(self, path: Path, header: RawHeader, width: int, height: int):
        self.path, self.header, self.width, self.height = path, header, width, height
        self.word_dtype = np.dtype("<u4") if header.evt_format == "2.0" else np.dtype("<u2")

    def chunks(self, chunk_words: int) -> Iterator[EventStream]:
        size = self.path.stat().st_size - self.header.data_offset
        if size % self.word_dtype.itemsize:
            raise EventDCError(
                f"truncated EVT {self.header.evt_format} data: {size} bytes is not a whole number "
                f"of {self.word_dtype.itemsize}-byte words", self.path)
        time_high = np.int64(0)
        state = np.array([0, 0, 0, 0, 0, -1], np.int64)
        with open(self.path, "rb") as f:
            f.seek(self.header.data_offset)
            first = True
            while True:
                words = np.fromfile(f, dtype=self.word_dtype, count=chunk_words)
                if len(words) == 0 and not first:  # a header without events is one empty chunk
                    break
                first = False
                if self.header.evt_format == "2.0":
                    x, y, t, p, time_high = _evt2_decode(words.astype(np.int64), time_high)
                else:
                    x, y, t, p = _evt3_decode(words.astype(np.int64), state)
                check_events(x, y, t, self.width, self.height, str(self.path))
                yield EventStream(x, y, t, p, self.width, self.height)


def iter_raw(path: str | os.PathLike, chunk_words: int = DEFAULT_CHUNK_WORDS,
             width: int | None = None, height: int | None = None) -> Iterator[EventStream]:
    """Stream a Prophesee RAW file (EVT 2.0 or 3.0) in chunks of ``chunk_words`` words."""
    path = Path(path)
    header = read_percent_header(path)
    if header.evt_format not in ("2.0", "3.0"):
        raise EventDCError(
            f"unsupported RAW encoding {header.evt_format!r} (supported: EVT 2.0, EVT 3.0); "
            "the header needs an '% evt 2.0' / '% evt 3.0' or '% format EVT3;...' line", path)
    width = width or header.width
    height = height or header.height
    if not width or not height:
        raise EventDCError("the RAW header gives no sensor size; pass width and height", path)
    yield from _RawDecoder(path, header, width, height).chunks(chunk_words)


# -- DAT ----------------------------------------------------------------------------------------
def iter_dat(path: str | os.PathLike, chunk_events: int = 1 << 22,
             width: int | None = None, height: int | None = None) -> Iterator[EventStream]:
    """Stream a Prophesee/ATIS DAT file: a ``%`` header, 2 bytes (type, size), 8-byte records."""
    path = Path(path)
    header = read_percent_header(path)
    with open(path, "rb") as f:
        f.seek(header.data_offset)
        type_size = f.read(2)
        if len(type_size) < 2:
            raise EventDCError("DAT file ends after its header (no event type/size bytes)", path)
        event_size = type_size[1]
        if event_size != 8:
            raise EventDCError(f"DAT event size is {event_size} bytes; only 8-byte CD records are supported",
                               path)
        data_offset = header.data_offset + 2
    nbytes = path.stat().st_size - data_offset
    if nbytes % 8:
        raise EventDCError(f"truncated DAT data: {nbytes} bytes is not a whole number of 8-byte records", path)
    version = _int_or_none(header.fields.get("version")) or 0
    # Version >= 2 packs x:14 y:14 p:4 bits; older ATIS files x:9 y:8 p:1.
    xbits, ybits = (14, 14) if version >= 2 else (9, 8)
    width, height = width or header.width, height or header.height
    records = np.memmap(path, dtype=np.dtype([("t", "<u4"), ("d", "<u4")]), mode="r", offset=data_offset,
                        shape=(nbytes // 8,))
    if width is None or height is None:  # N-CARS-style files carry no geometry: take the data's extent
        d = records["d"]
        width = width or (int((d & ((1 << xbits) - 1)).max()) + 1 if len(d) else 1)
        height = height or (int(((d >> xbits) & ((1 << ybits) - 1)).max()) + 1 if len(d) else 1)
    t_wraps = 0
    last = 0
    for start in range(0, max(len(records), 1), chunk_events):  # no records: one empty chunk
        rec = np.asarray(records[start:start + chunk_events])
        t = rec["t"].astype(np.int64)
        # 32-bit microsecond counters wrap after 71 minutes.
        wrap = np.concatenate([[t[0] < last], np.diff(t) < -(1 << 31)]) if len(t) else np.zeros(0, bool)
        t += (t_wraps + np.cumsum(wrap)) << 32
        t_wraps += int(wrap.sum())
        last = int(rec["t"][-1]) if len(rec) else last
        d = rec["d"]
        x = d & ((1 << xbits) - 1)
        y = (d >> xbits) & ((1 << ybits) - 1)
        p = (d >> (xbits + ybits)) & 1
        check_events(x, y, t, width, height, str(path))
        yield EventStream(x, y, t, p.astype(np.int8) * 2 - 1, width, height)
