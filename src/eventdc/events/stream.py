"""The event-stream type: columns x, y (uint16), t (int64 us), p (int8, +-1) and the sensor size."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

import cv2
import numpy as np

from eventdc.errors import EventDCError


@dataclass
class EventStream:
    """A time-sorted event stream of one sensor.

    ``t`` is in microseconds. ``t_offset`` (us) is kept apart from ``t`` only on disk (DSEC stores
    32-bit times relative to it); in memory ``t`` is absolute.
    """

    x: np.ndarray
    y: np.ndarray
    t: np.ndarray
    p: np.ndarray
    width: int
    height: int

    def __post_init__(self) -> None:
        self.x = np.asarray(self.x, dtype=np.uint16)
        self.y = np.asarray(self.y, dtype=np.uint16)
        self.t = np.asarray(self.t, dtype=np.int64)
        self.p = np.asarray(self.p, dtype=np.int8)
        self.width, self.height = int(self.width), int(self.height)
        n = len(self.t)
        if not (len(self.x) == len(self.y) == len(self.p) == n):
            raise EventDCError(
                f"event columns differ in length: x={len(self.x)} y={len(self.y)} t={n} p={len(self.p)}")

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def empty(cls, width: int, height: int) -> "EventStream":
        z = np.zeros(0)
        return cls(z, z, z, z, width, height)

    @classmethod
    def from_arrays(cls, x, y, t, p, width: int, height: int, source: str | None = None,
                    validate: bool = True) -> "EventStream":
        """Build a stream from raw columns; polarity may be {0,1}, {-1,1} or bool.

        With ``validate``, coordinates outside the sensor and decreasing timestamps raise an
        :class:`EventDCError` naming ``source``.
        """
        x, y, t, p = (np.asarray(a) for a in (x, y, t, p))
        p = np.where(p > 0, 1, -1).astype(np.int8)
        if validate:
            check_events(x, y, t, width, height, source)
        return cls(x, y, t, p, width, height)

    # -- basic properties ---------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.t)

    @property
    def duration_us(self) -> int:
        return int(self.t[-1] - self.t[0]) if len(self) else 0

    def __getitem__(self, index) -> "EventStream":
        return EventStream(self.x[index], self.y[index], self.t[index], self.p[index],
                           self.width, self.height)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, EventStream):
            return NotImplemented
        return (self.width, self.height) == (other.width, other.height) and all(
            np.array_equal(a, b) for a, b in zip(self.columns(), other.columns()))

    def columns(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return self.x, self.y, self.t, self.p

    # -- time slicing -------------------------------------------------------------------------
    def index_range(self, t_start_us: int, t_end_us: int) -> tuple[int, int]:
        """Indices [i, j) of events with t_start <= t < t_end (binary search; t must be sorted)."""
        i = int(np.searchsorted(self.t, t_start_us, side="left"))
        j = int(np.searchsorted(self.t, t_end_us, side="left"))
        return i, max(i, j)

    def slice_time(self, t_start_us: int, t_end_us: int) -> "EventStream":
        """Events with t_start <= t < t_end."""
        if t_end_us < t_start_us:
            raise EventDCError(f"time window ends before it starts: [{t_start_us}, {t_end_us}) us")
        i, j = self.index_range(t_start_us, t_end_us)
        return self[i:j]

    def window(self, t_center_us: int, half_width_us: int) -> "EventStream":
        """Events within +-half_width of t_center (the EventDC input window)."""
        return self.slice_time(t_center_us - half_width_us, t_center_us + half_width_us)

    # -- geometry -----------------------------------------------------------------------------
    def crop(self, x0: int, y0: int, width: int, height: int) -> "EventStream":
        """Keep events inside the box and shift them to its origin; the sensor becomes the box."""
        if width <= 0 or height <= 0:
            raise EventDCError(f"crop size must be positive, got {width}x{height}")
        x = self.x.astype(np.int64) - x0
        y = self.y.astype(np.int64) - y0
        keep = (x >= 0) & (x < width) & (y >= 0) & (y < height)
        return EventStream(x[keep], y[keep], self.t[keep], self.p[keep], width, height)

    def flip_x(self) -> "EventStream":
        return EventStream(self.width - 1 - self.x.astype(np.int64), self.y, self.t, self.p,
                           self.width, self.height)

    def flip_y(self) -> "EventStream":
        return EventStream(self.x, self.height - 1 - self.y.astype(np.int64), self.t, self.p,
                           self.width, self.height)

    def remap(self, coord_map: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Float (x, y) of every event through an H x W x 2 map (DSEC ``rectify_map`` layout).

        The result feeds :func:`eventdc.events.to_voxel_grid`, which splats float coordinates.
        """
        coord_map = np.asarray(coord_map)
        if coord_map.shape != (self.height, self.width, 2):
            raise EventDCError(f"remap expects a {self.height}x{self.width}x2 map, got {coord_map.shape}")
        xy = coord_map[self.y, self.x]
        return xy[:, 0].astype(np.float32), xy[:, 1].astype(np.float32)


def check_events(x: np.ndarray, y: np.ndarray, t: np.ndarray, width: int, height: int,
                 source: str | None = None) -> None:
    """Raise :class:`EventDCError` on coordinates outside the sensor or decreasing timestamps."""
    if width <= 0 or height <= 0:
        raise EventDCError(f"sensor size must be positive, got {width}x{height}", source)
    if len(t) == 0:
        return
    bad = (x < 0) | (x >= width) | (y < 0) | (y >= height)
    if bad.any():
        i = int(np.argmax(bad))
        raise EventDCError(
            f"event {i} at (x={int(x[i])}, y={int(y[i])}) lies outside the {width}x{height} sensor "
            f"({int(bad.sum())} such events)", source)
    dec = np.diff(t) < 0
    if dec.any():
        i = int(np.argmax(dec))
        raise EventDCError(
            f"timestamps decrease at event {i + 1} ({int(t[i])} -> {int(t[i + 1])} us); "
            "events must be sorted by time", source)


def concatenate(streams: Sequence[EventStream] | Iterable[EventStream]) -> EventStream:
    """Join streams of the same sensor, in order; the result must stay time-sorted."""
    streams = list(streams)
    if not streams:
        raise EventDCError("cannot concatenate zero event streams")
    size = (streams[0].width, streams[0].height)
    for s in streams[1:]:
        if (s.width, s.height) != size:
            raise EventDCError(f"cannot concatenate streams of sensors {size} and {(s.width, s.height)}")
    prev_end = None
    for s in streams:
        if len(s):
            if prev_end is not None and s.t[0] < prev_end:
                raise EventDCError(
                    f"streams overlap in time ({int(s.t[0])} us < {int(prev_end)} us); sort them first")
            prev_end = s.t[-1]
    cols = [np.concatenate([c[k] for c in (s.columns() for s in streams)]) for k in range(4)]
    return EventStream(*cols, *size)


def ms_to_idx(t_us: np.ndarray, num_ms: int | None = None) -> np.ndarray:
    """DSEC's millisecond index: ``ms_to_idx[ms]`` is the first event with ``t >= ms * 1000``.

    ``t_us`` is relative to the file's ``t_offset``. By default it covers ms = 0 .. floor(t_last/1000).
    """
    t_us = np.asarray(t_us, dtype=np.int64)
    if num_ms is None:
        num_ms = int(t_us[-1]) // 1000 + 1 if len(t_us) else 1
    return np.searchsorted(t_us, np.arange(num_ms, dtype=np.int64) * 1000, side="left").astype(np.uint64)


def undistortion_map(K: np.ndarray, dist: np.ndarray, width: int, height: int,
                     K_new: np.ndarray | None = None) -> np.ndarray:
    """H x W x 2 map from each distorted pixel to its undistorted (x, y) in ``K_new`` (default K).

    For stereo rectification pass the rectified projection as ``K_new``; with a rotation, use
    ``cv2.undistortPoints(..., R=R, P=P)`` directly, in the same layout.
    """
    K = np.asarray(K, dtype=np.float64).reshape(3, 3)
    K_new = K if K_new is None else np.asarray(K_new, dtype=np.float64).reshape(3, 3)
    xs, ys = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    pts = np.stack([xs.ravel(), ys.ravel()], axis=1)[:, None, :]
    und = cv2.undistortPoints(pts, K, np.asarray(dist, dtype=np.float64), P=K_new)
    return und.reshape(height, width, 2).astype(np.float32)
