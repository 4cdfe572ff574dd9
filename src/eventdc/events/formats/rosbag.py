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
        for msg in _messages(reader, event_conns, path):
            w, h = width or int(msg.width), height or int(msg.height)
            if size is not None and (w, h) != size:
                raise EventDCError(f"the sensor size changes from {size[0]}x{size[1]} to {w}x{h} within "
                                   f"{event_conns[0].topic}", path)
            size = (w, h)
            evs = msg.events
            x = np.fromiter((e.x for e in evs), np.int64, len(evs))
            y = np.fromiter((e.y for e in evs), np.int64, len(evs))
            t = np.fromiter((_stamp_us(e.ts) for e in evs), np.int64, len(evs))
            p = np.fromiter((e.polarity for e in evs), np.int8, len(evs))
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


def _messages(reader, connections, path: Path) -> Iterator:
    """The deserialised messages; a corrupt bag's errors (rosbags' own types, struct errors, even
    failed assertions) become one EventDCError."""
    messages = reader.messages(connections=connections)
    while True:
        try:
            conn, _, raw = next(messages)
            msg = reader.deserialize(raw, conn.msgtype)
        except StopIteration:
            return
        except Exception as exc:
            raise EventDCError(f"corrupt ROS bag message ({describe(exc)})", path) from None
        yield msg


def _join(parts, width: int, height: int, source: str) -> EventStream:
    """One chunk from several messages, checked as a whole (sensor bounds, time order)."""
    x, y, t, p = (np.concatenate([part[k] for part in parts]) for k in range(4))
    check_events(x, y, t, width, height, source)
    return EventStream(x, y, t, np.where(p > 0, 1, -1), width, height)
