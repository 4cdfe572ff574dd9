"""ROS1 and ROS2 bags holding ``dvs_msgs/EventArray`` (the rpg_dvs_ros driver), through ``rosbags``.

The message types are registered here, so bags recorded without embedded definitions (ROS2) read
too. A bag is a file (ROS1 ``.bag``) or a folder (ROS2, with ``metadata.yaml``).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterator

import numpy as np

from eventdc.errors import EventDCError
from eventdc.events.formats._corrupt import describe
from eventdc.events.stream import EventStream, check_events

EVENT_MSG = """uint16 x
uint16 y
time ts
bool polarity
"""
EVENT_ARRAY_MSG = """std_msgs/Header header
uint32 height
uint32 width
dvs_msgs/Event[] events
"""
EVENT_ARRAY_TYPES = ("dvs_msgs/msg/EventArray", "dvs_msgs/EventArray")


def dvs_typestore(ros2: bool):
    """A rosbags typestore that knows ``dvs_msgs/msg/Event`` and ``dvs_msgs/msg/EventArray``."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE if ros2 else Stores.ROS1_NOETIC)
    types = {}
    types.update(get_types_from_msg(EVENT_MSG, "dvs_msgs/msg/Event"))
    types.update(get_types_from_msg(EVENT_ARRAY_MSG, "dvs_msgs/msg/EventArray"))
    store.register(types)
    return store


def is_rosbag(path: Path) -> bool:
    return path.suffix == ".bag" or (path.is_dir() and (path / "metadata.yaml").is_file())


def _stamp_us(ts) -> int:
    return int(ts.sec) * 1_000_000 + int(ts.nanosec) // 1000


def iter_rosbag(path: str | os.PathLike, topic: str | None = None, chunk_events: int = 1 << 22,
                width: int | None = None, height: int | None = None) -> Iterator[EventStream]:
    """Stream the events of one EventArray topic (the only one, or ``topic``)."""
    from rosbags.highlevel import AnyReader

    path = Path(path)
    if not path.exists():
        raise EventDCError("file not found", path)
    store = dvs_typestore(ros2=path.is_dir())
    try:
        reader = AnyReader([path], default_typestore=store)
        reader.open()
    except Exception as exc:  # rosbags raises its own reader errors
        raise EventDCError(f"not a readable ROS bag ({describe(exc)})", path) from None
    try:
        event_conns = [c for c in reader.connections if c.msgtype in EVENT_ARRAY_TYPES]
        if topic is not None:
            event_conns = [c for c in event_conns if c.topic == topic]
        if not event_conns:
            have = sorted({f"{c.topic} ({c.msgtype})" for c in reader.connections})
            want = f"topic {topic!r} of type dvs_msgs/EventArray" if topic else "a dvs_msgs/EventArray topic"
            raise EventDCError(f"no {want}; the bag has: {', '.join(have) or 'nothing'}", path)
        topics = {c.topic for c in event_conns}
        if len(topics) > 1:
            raise EventDCError(f"several EventArray topics {sorted(topics)}; choose one with topic=", path)
        source = f"{path}:{event_conns[0].topic}"
        pending: list[tuple[np.ndarray, ...]] = []
        n_pending = total = 0
        size = None
        for (msg_w, msg_h), x, y, t, p in _event_arrays(reader, event_conns, path):
            w, h = width or msg_w, height or msg_h
            if size is not None and (w, h) != size:
                raise EventDCError(f"the sensor size changes from {size[0]}x{size[1]} to {w}x{h} within "
                                   f"{event_conns[0].topic}", path)
            size = (w, h)
            pending.append((x, y, t, p))
            n_pending += len(t)
            total += len(t)
            if n_pending >= chunk_events:
                yield _join(pending, w, h, source)
                pending, n_pending = [], 0
        if total == 0:
            raise EventDCError(f"topic {event_conns[0].topic} holds no events", path)
        if pending:
            yield _join(pending, w, h, source)
    finally:
        reader.close()


# dvs_msgs/Event as serialised: ROS1 packs fields; ROS2 CDR aligns each field to its size, measured
# from the start of the payload, so the first event (at a 4-aligned offset) is laid out differently
# from the next ones (at 2 mod 4), which then repeat every 16 bytes.
_ROS1_EVENT = np.dtype([("x", "<u2"), ("y", "<u2"), ("sec", "<u4"), ("nsec", "<u4"), ("p", "u1")])
_CDR_FIRST = np.dtype({"names": ["x", "y", "sec", "nsec", "p"], "formats": ["<u2", "<u2", "<i4", "<u4", "u1"],
                       "offsets": [0, 2, 4, 8, 12], "itemsize": 14})
_CDR_NEXT = np.dtype({"names": ["x", "y", "sec", "nsec", "p"], "formats": ["<u2", "<u2", "<i4", "<u4", "u1"],
                      "offsets": [0, 2, 6, 10, 14], "itemsize": 16})


def _decode_raw(raw: bytes, ros2: bool) -> tuple[tuple[int, int], np.ndarray, ...] | None:
    """Vectorised decode of a serialised EventArray; None when the bytes are not the expected layout
    (then the generic deserialiser decides)."""
    buf = memoryview(raw)
    try:
        if ros2:
            if bytes(buf[:2]) != b"\x00\x01":  # little-endian CDR only
                return None
            base = 4
            pos = base + 8  # header.stamp
            (name_len,) = np.frombuffer(buf, "<u4", 1, pos)
            pos += 4 + int(name_len)
            pos = base + ((pos - base + 3) & ~3)
        else:
            base = 0
            pos = 12  # header.seq, header.stamp
            (name_len,) = np.frombuffer(buf, "<u4", 1, pos)
            pos += 4 + int(name_len)
        height, width, n = (int(v) for v in np.frombuffer(buf, "<u4", 3, pos))
        pos += 12
        if not ros2:
            if len(raw) - pos != n * _ROS1_EVENT.itemsize:
                return None
            ev = np.frombuffer(buf, _ROS1_EVENT, n, pos)
            cols = [ev[k] for k in ("x", "y", "sec", "nsec", "p")]
        else:
            if n == 0:
                cols = [np.zeros(0, np.int64)] * 5
            else:
                if len(raw) - pos < 13 + 16 * (n - 1):
                    return None
                # The last event's trailing padding may be absent: read through a padded copy.
                events = bytes(buf[pos:]) + b"\x00" * 16
                first = np.frombuffer(events, _CDR_FIRST, 1)
                rest = np.frombuffer(events, _CDR_NEXT, n - 1, _CDR_FIRST.itemsize)
                cols = [np.concatenate((first[k], rest[k])) for k in ("x", "y", "sec", "nsec", "p")]
    except ValueError:  # buffer shorter than a field
        return None
    x, y, sec, nsec, p = cols
    t = sec.astype(np.int64) * 1_000_000 + nsec.astype(np.int64) // 1000
    return (width, height), x.astype(np.int64), y.astype(np.int64), t, p.astype(np.int8)


def _event_arrays(reader, connections, path: Path) -> Iterator:
    """(size, x, y, t, p) per EventArray message: the vectorised decoder, else rosbags' deserialiser."""
    ros2 = path.is_dir()
    messages = reader.messages(connections=connections)
    while True:
        try:
            conn, _, raw = next(messages)
        except StopIteration:
            return
        except Exception as exc:
            raise EventDCError(f"corrupt ROS bag message ({describe(exc)})", path) from None
        decoded = _decode_raw(raw, ros2)
        if decoded is not None:
            yield decoded
            continue
        try:
            msg = reader.deserialize(raw, conn.msgtype)
        except Exception as exc:
            raise EventDCError(f"corrupt ROS bag message ({describe(exc)})", path) from None
        evs = msg.events
        yield ((int(msg.width), int(msg.height)),
               np.fromiter((e.x for e in evs), np.int64, len(evs)),
               np.fromiter((e.y for e in evs), np.int64, len(evs)),
               np.fromiter((_stamp_us(e.ts) for e in evs), np.int64, len(evs)),
               np.fromiter((e.polarity for e in evs), np.int8, len(evs)))


def _join(parts, width: int, height: int, source: str) -> EventStream:
    """One chunk from several messages, checked as a whole (sensor bounds, time order)."""
    x, y, t, p = (np.concatenate([part[k] for part in parts]) for k in range(4))
    check_events(x, y, t, width, height, source)
    return EventStream(x, y, t, np.where(p > 0, 1, -1), width, height)
