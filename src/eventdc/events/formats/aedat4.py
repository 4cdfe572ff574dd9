"""AEDAT 4.0 (iniVation DV) reader, with its own flatbuffer decoding (no extra dependency).

Layout: ``#!AER-DAT4.0\\r\\n``, an int32 header size, an ``IOHE`` flatbuffer (compression,
data-table position, an XML description of the streams), then packets of
``int32 stream id, int32 size, payload``. Each payload is a (compressed) size-prefixed flatbuffer;
event packets (``EVTS``) hold a vector of 16-byte structs ``{int64 t, int16 x, int16 y, bool on}``.
"""

from __future__ import annotations

import os
import struct
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from eventdc.errors import EventDCError
from eventdc.events.stream import EventStream, check_events

MAGIC = b"#!AER-DAT4.0\r\n"
_EVENT_DTYPE = np.dtype([("t", "<i8"), ("x", "<i2"), ("y", "<i2"), ("on", "u1"), ("pad", "V3")])


class _Flatbuffer:
    """Just enough flatbuffer reading for AEDAT4: tables, scalars, strings and struct vectors."""

    def __init__(self, buf: bytes, path: Path):
        self.buf, self.path = buf, path

    def _unpack(self, fmt: str, offset: int):
        try:
            return struct.unpack_from(fmt, self.buf, offset)[0]
        except struct.error:
            raise EventDCError(f"corrupt flatbuffer (offset {offset} outside {len(self.buf)} bytes)",
                               self.path) from None

    def root(self, size_prefixed: bool = False) -> int:
        base = 4 if size_prefixed else 0
        return base + self._unpack("<I", base)

    def field(self, table: int, index: int) -> int | None:
        """Absolute offset of field ``index`` of the table at ``table``, or None when absent."""
        vtable = table - self._unpack("<i", table)
        vsize = self._unpack("<H", vtable)
        if 4 + 2 * index >= vsize:
            return None
        rel = self._unpack("<H", vtable + 4 + 2 * index)
        return table + rel if rel else None

    def scalar(self, table: int, index: int, fmt: str, default):
        pos = self.field(table, index)
        return default if pos is None else self._unpack(fmt, pos)

    def vector(self, table: int, index: int) -> tuple[int, int]:
        """(start, length) of the vector in field ``index``; (0, 0) when absent."""
        pos = self.field(table, index)
        if pos is None:
            return 0, 0
        start = pos + self._unpack("<I", pos)
        return start + 4, self._unpack("<I", start)

    def string(self, table: int, index: int) -> str:
        start, length = self.vector(table, index)
        return self.buf[start:start + length].decode("utf-8", errors="replace")


def _decompressor(kind: int, path: Path) -> Callable[[bytes], bytes]:
    if kind == 0:
        return lambda b: b
    if kind in (1, 2):
        import lz4.frame
        return lz4.frame.decompress
    if kind in (3, 4):
        try:
            from backports import zstd  # Python < 3.14
        except ImportError:
            try:
                from compression import zstd  # type: ignore[no-redef]
            except ImportError:
                raise EventDCError("ZSTD-compressed AEDAT4 needs the 'backports.zstd' package", path) from None
        return zstd.decompress
    raise EventDCError(f"unknown AEDAT4 compression type {kind}", path)


def read_aedat4_header(path: str | os.PathLike) -> dict:
    """Parse the file header: compression, data-table position, and the event streams' sizes."""
    path = Path(path)
    with open(path, "rb") as f:
        head = f.read(len(MAGIC) + 4)
        if not head.startswith(MAGIC):
            raise EventDCError(f"not an AEDAT 4.0 file (magic {head[:len(MAGIC)]!r})", path)
        if len(head) < len(MAGIC) + 4:
            raise EventDCError("truncated AEDAT4 header", path)
        size = struct.unpack("<i", head[len(MAGIC):])[0]
        if size <= 0 or size > path.stat().st_size:  # corrupt: do not read (or allocate) past the file
            raise EventDCError(f"truncated or corrupt AEDAT4 header (size field {size})", path)
        raw = f.read(size)
    if len(raw) != size:
        raise EventDCError(f"truncated AEDAT4 header ({len(raw)} of {size} bytes)", path)
    fb = _Flatbuffer(raw, path)
    root = fb.root()
    compression = fb.scalar(root, 0, "<i", 0)
    data_table = fb.scalar(root, 1, "<q", -1)
    xml = fb.string(root, 2)
    try:
        info = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise EventDCError(f"AEDAT4 stream description is not valid XML ({exc})", path) from None
    streams = {}
    for node in info.iter("node"):
        attrs = {a.get("key"): a.text for a in node.findall("attr")}
        if "typeIdentifier" not in attrs:
            continue
        sizes = {}
        for sub in node.findall("node"):
            sizes.update({a.get("key"): a.text for a in sub.findall("attr")})
        try:
            streams[int(node.get("name"))] = {
                "type": attrs["typeIdentifier"], "name": attrs.get("originalOutputName"),
                "width": int(sizes.get("sizeX", 0) or 0), "height": int(sizes.get("sizeY", 0) or 0)}
        except (TypeError, ValueError):
            raise EventDCError(f"corrupt AEDAT4 stream description (stream {node.get('name')!r}: "
                               "id, sizeX and sizeY must be integers)", path) from None
    return {"compression": compression, "data_table": data_table, "streams": streams,
            "data_offset": len(MAGIC) + 4 + size}


def iter_aedat4(path: str | os.PathLike, chunk_events: int = 1 << 22,
                stream_id: int | None = None) -> Iterator[EventStream]:
    """Stream the polarity events of an AEDAT4 file (the first ``EVTS`` stream by default)."""
    path = Path(path)
    header = read_aedat4_header(path)
    event_streams = {k: v for k, v in header["streams"].items() if v["type"] == "EVTS"}
    if not event_streams:
        raise EventDCError("the file holds no event (EVTS) stream", path)
    if stream_id is None:
        stream_id = min(event_streams)
    if stream_id not in event_streams:
        raise EventDCError(f"no event stream with id {stream_id} (have {sorted(event_streams)})", path)
    width, height = event_streams[stream_id]["width"], event_streams[stream_id]["height"]
    decompress = _decompressor(header["compression"], path)
    file_size = path.stat().st_size
    end = header["data_table"] if header["data_table"] > 0 else file_size
    pending: list[np.ndarray] = []
    pending_n = 0
    yielded = False

    def flush() -> EventStream:
        ev = np.concatenate(pending) if pending else np.zeros(0, _EVENT_DTYPE)
        check_events(ev["x"], ev["y"], ev["t"], width, height, str(path))
        return EventStream(ev["x"], ev["y"], ev["t"], np.where(ev["on"] > 0, 1, -1), width, height)

    with open(path, "rb") as f:
        f.seek(header["data_offset"])
        pos = header["data_offset"]
        while pos < end:
            head = f.read(8)
            if len(head) == 0:
                break
            if len(head) < 8:
                raise EventDCError(f"truncated packet header at byte {pos}", path)
            sid, size = struct.unpack("<ii", head)
            left = file_size - pos - 8
            if not 0 <= size <= left:  # checked before reading: a corrupt size must not allocate gigabytes
                raise EventDCError(f"truncated or corrupt packet at byte {pos} (size {size}, {left} bytes left)",
                                   path)
            payload = f.read(size)
            pos += 8 + size
            if sid != stream_id:
                continue
            try:
                buf = decompress(payload)
            except Exception as exc:  # lz4/zstd raise their own types
                raise EventDCError(f"packet at byte {pos - 8 - size} does not decompress ({exc})", path) from None
            fb = _Flatbuffer(buf, path)
            start, n = fb.vector(fb.root(size_prefixed=True), 0)
            if start + n * _EVENT_DTYPE.itemsize > len(buf):
                raise EventDCError(f"event packet at byte {pos - 8 - size} is shorter than its count {n}", path)
            pending.append(np.frombuffer(buf, _EVENT_DTYPE, count=n, offset=start))
            pending_n += n
            if pending_n >= chunk_events:
                yield flush()
                pending, pending_n, yielded = [], 0, True
    if pending or not yielded:
        yield flush()
