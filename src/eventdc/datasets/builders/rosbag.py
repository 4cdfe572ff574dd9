"""``eventdc build rosbag``: a ROS1/ROS2 recording of camera, event camera and LiDAR -> eventdc layout.

Three streaming passes over the bag (memory stays bounded for long recordings):

1. header stamps of every image and LiDAR message; each image is paired with the LiDAR scan
   nearest in time (within ``output.max_sync_us``);
2. the events (through :func:`eventdc.events.formats.rosbag.iter_rosbag`): the window
   ``event_window_us`` around every image, moved into the output view, saved per sample;
3. images and scans again: the image is undistorted and rotated into the output view, the scan is
   projected (z-buffer, occlusion window) for the GT, and the sparse input keeps the GT pixels of
   every ``sparse_beam_step``-th beam.

The output view is the event camera (default; RGB is moved into it through the plane
``output.rgb_plane_depth_m``, at infinity by default, so a camera-to-event baseline b leaves
``f*b*|1/Z - 1/d|`` px of parallax at depth Z) or the colour camera (events are moved into it
at infinite depth). LiDAR points are projected with the full extrinsics, so depth is exact.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from eventdc.checks import positive_int
from eventdc.datasets.builders.common import (EventWindowStore, check_resume, finish_dataset, frame_keys,
                                              sequence_done)
from eventdc.datasets.external import centered_crop_box, remap_events
from eventdc.datasets.layout import DatasetWriter, make_meta
from eventdc.datasets.rigs import TRIGGER_EDGES, Rig, load_rig, presets
from eventdc.errors import EventDCError
from eventdc.events.formats import read_triggers
from eventdc.events.formats.rosbag import EVENT_ARRAY_TYPES, dvs_typestore, iter_rosbag
from eventdc.events.stream import EventStream, concatenate
from eventdc.geometry import project_points, transform_points

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/Image")
COMPRESSED_TYPES = ("sensor_msgs/msg/CompressedImage", "sensor_msgs/CompressedImage")
CLOUD_TYPES = ("sensor_msgs/msg/PointCloud2", "sensor_msgs/PointCloud2")
TIME_REFERENCE_TYPES = ("sensor_msgs/msg/TimeReference", "sensor_msgs/TimeReference")
_FIELD_DTYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
_BAYER = {"bayer_rggb8": cv2.COLOR_BayerBG2RGB, "bayer_bggr8": cv2.COLOR_BayerRG2RGB,
          "bayer_gbrg8": cv2.COLOR_BayerGR2RGB, "bayer_grbg8": cv2.COLOR_BayerGB2RGB}


def stamp_us(msg) -> int:
    return _time_us(msg.header.stamp)


def _time_us(stamp) -> int:
    return int(stamp.sec) * 1_000_000 + int(stamp.nanosec) // 1000


def trigger_time_us(msg, msgtype: str, source: str = "") -> int:
    """A trigger message's time: ``time_ref`` of a sensor_msgs/TimeReference, else its header stamp."""
    if msgtype in TIME_REFERENCE_TYPES:
        return _time_us(msg.time_ref)
    if not hasattr(msg, "header"):
        raise EventDCError(f"trigger messages of type {msgtype} have no header stamp (use sensor_msgs/TimeReference "
                           "or a message with a header)", source)
    return stamp_us(msg)


def align_to_triggers(image_stamps: list[int], trigger_us: np.ndarray, max_dt_us: int) -> list[int | None]:
    """Each image's trigger time: the trigger nearest its stamp within ``max_dt_us``, else None.

    A trigger nearest to two images goes to the closer one (a dropped frame leaves its trigger unused,
    a spurious trigger is never nearest to any image)."""
    trigger_us = np.sort(np.asarray(trigger_us, np.int64))
    aligned: list[int | None] = [None] * len(image_stamps)
    if not len(trigger_us):
        return aligned
    stamps = np.asarray(image_stamps, np.int64)
    right = np.minimum(np.searchsorted(trigger_us, stamps), len(trigger_us) - 1)
    left = np.maximum(right - 1, 0)
    nearest = np.where(np.abs(trigger_us[left] - stamps) <= np.abs(trigger_us[right] - stamps), left, right)
    dt = np.abs(trigger_us[nearest] - stamps)
    claimed: dict[int, int] = {}  # trigger -> image
    for i in np.flatnonzero(dt <= max_dt_us):
        j = int(nearest[i])
        if j not in claimed or dt[i] < dt[claimed[j]]:
            claimed[j] = int(i)
    for j, i in claimed.items():
        aligned[i] = int(trigger_us[j])
    return aligned


def load_triggers(rig: Rig, bag: Path, trigger_stamps: list[int]) -> np.ndarray | None:
    """The rig's trigger times on the bag's clock (``clock_offset_us`` added), or None without triggers."""
    cfg = rig.triggers
    if cfg["file"]:
        path = Path(cfg["file"])
        if not path.is_file():
            raise EventDCError("trigger file not found (rig triggers.file)", path)
        stream = read_triggers(path)
        times = stream.channel_events(int(cfg["channel"]), TRIGGER_EDGES[cfg["edge"]])
        if not len(times):
            have = ", ".join(f"{c}: {v['count']}" for c, v in stream.summary()["channels"].items()) or "none"
            raise EventDCError(f"no {cfg['edge']} trigger on channel {cfg['channel']} (triggers per channel: {have})",
                               path)
    elif cfg["topic"]:
        times = np.asarray(trigger_stamps, np.int64)
        if not len(times):
            raise EventDCError(f"trigger topic {cfg['topic']} has no messages", bag)
    else:
        return None
    return np.asarray(times, np.int64) + int(cfg["clock_offset_us"])


# -- message decoding --------------------------------------------------------------------------
def decode_image(msg, msgtype: str, source: str = "") -> np.ndarray:
    """sensor_msgs/Image or CompressedImage -> H x W x 3 uint8 RGB."""
    if msgtype in COMPRESSED_TYPES:
        img = cv2.imdecode(np.frombuffer(bytes(msg.data), np.uint8), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise EventDCError(f"cannot decode compressed image (format {msg.format!r})", source)
        if img.dtype == np.uint16:
            img = (img >> 8).astype(np.uint8)
        if img.ndim == 2:
            return cv2.cvtColor(img, cv2.COLOR_GRAY2RGB)
        return cv2.cvtColor(img, cv2.COLOR_BGRA2RGB if img.shape[2] == 4 else cv2.COLOR_BGR2RGB)
    enc = msg.encoding.lower()
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    depth = {"rgb8": (3, "u1"), "bgr8": (3, "u1"), "rgba8": (4, "u1"), "bgra8": (4, "u1"), "mono8": (1, "u1"),
             "8uc1": (1, "u1"), "mono16": (1, "u2"), "16uc1": (1, "u2"), **{k: (1, "u1") for k in _BAYER}}
    if enc not in depth:
        raise EventDCError(f"unsupported image encoding {msg.encoding!r} (rgb8, bgr8, rgba8, bgra8, mono8, "
                           "mono16, bayer_*8)", source)
    ch, dt = depth[enc]
    dtype = np.dtype(dt).newbyteorder(">" if msg.is_bigendian else "<")
    data = np.frombuffer(bytes(msg.data), np.uint8)
    if data.size < h * step or step < w * ch * dtype.itemsize:
        raise EventDCError(f"image data has {data.size} bytes, {h} rows of step {step} need {h * step}", source)
    rows = data[:h * step].reshape(h, step)[:, :w * ch * dtype.itemsize]
    img = np.ascontiguousarray(rows).view(dtype).reshape(h, w, ch) if ch > 1 else \
        np.ascontiguousarray(rows).view(dtype).reshape(h, w)
    if img.dtype.itemsize == 2:
        img = (img.astype(np.uint16) >> 8).astype(np.uint8)
    if enc in _BAYER:
        return cv2.cvtColor(img, _BAYER[enc])
    if ch == 1:
        return cv2.cvtColor(img, cv2.COLOR_GRAY2RGB)
    conv = {"rgb8": None, "bgr8": cv2.COLOR_BGR2RGB, "rgba8": cv2.COLOR_RGBA2RGB, "bgra8": cv2.COLOR_BGRA2RGB}[enc]
    return np.ascontiguousarray(img) if conv is None else cv2.cvtColor(img, conv)


def cloud_fields(msg, source: str = "") -> dict[str, np.ndarray]:
    """The named fields of a sensor_msgs/PointCloud2 as 1-D arrays (one value per point)."""
    n = int(msg.width) * int(msg.height)
    order = ">" if msg.is_bigendian else "<"
    names, formats, offsets = [], [], []
    for f in msg.fields:
        if f.datatype not in _FIELD_DTYPES:
            raise EventDCError(f"PointCloud2 field {f.name!r} has unknown datatype {f.datatype}", source)
        names.append(f.name)
        formats.append((order + _FIELD_DTYPES[f.datatype], (int(f.count),)) if f.count > 1 else order + _FIELD_DTYPES[f.datatype])
        offsets.append(int(f.offset))
    dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": int(msg.point_step)})
    data = bytes(msg.data)
    row_step = int(msg.row_step) or int(msg.point_step) * int(msg.width)
    if len(data) < row_step * int(msg.height) or row_step < int(msg.point_step) * int(msg.width):
        raise EventDCError(f"PointCloud2 holds {len(data)} bytes, expected {row_step * int(msg.height)}", source)
    rows = [np.frombuffer(data, dtype, count=int(msg.width), offset=r * row_step) for r in range(int(msg.height))]
    points = np.concatenate(rows) if rows else np.zeros(0, dtype)
    assert len(points) == n
    return {name: points[name] for name in names}


def elevation_beams(xyz: np.ndarray, beams: int) -> np.ndarray:
    """Beam index estimated from the elevation angle, ``beams`` equal bins over the scan's range."""
    elev = np.arctan2(xyz[:, 2], np.hypot(xyz[:, 0], xyz[:, 1]))
    lo, hi = float(elev.min()), float(elev.max())
    if hi <= lo:
        return np.zeros(len(xyz), np.int64)
    return np.clip(((elev - lo) / (hi - lo) * beams).astype(np.int64), 0, beams - 1)


class ScanDecoder:
    """PointCloud2 -> (N, 3) points in the LiDAR frame, beam ids and per-point times (or None)."""

    def __init__(self, lidar_cfg: dict, source: str):
        self.cfg, self.source = lidar_cfg, source
        self.warned = False
        self.used_elevation = False

    def __call__(self, msg) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        fields = cloud_fields(msg, self.source)
        missing = [c for c in "xyz" if c not in fields]
        if missing:
            raise EventDCError(f"PointCloud2 lacks fields {missing}; has {sorted(fields)}", self.source)
        xyz = np.column_stack([fields[c].astype(np.float64) for c in "xyz"])
        keep = np.isfinite(xyz).all(1) & (np.abs(xyz).sum(1) > 0)
        rng = np.linalg.norm(xyz, axis=1)
        if float(self.cfg.get("min_range_m") or 0) > 0:
            keep &= rng >= float(self.cfg["min_range_m"])
        if float(self.cfg.get("max_range_m") or 0) > 0:
            keep &= rng <= float(self.cfg["max_range_m"])
        ring_name = self.cfg.get("ring_field") or "ring"
        if ring_name in fields:
            ring = fields[ring_name].astype(np.int64)
        else:
            if not self.warned:
                tqdm.write(f"warning: {self.source}: no {ring_name!r} field in the point cloud (fields: "
                           f"{', '.join(sorted(fields))}); estimating beams by binning elevation into "
                           f"{int(self.cfg['beams'])} bins", file=sys.stderr)
                self.warned = True
            self.used_elevation = True
            ring = elevation_beams(xyz, int(self.cfg["beams"])) if len(xyz) else np.zeros(0, np.int64)
        times = None
        tname = self.cfg.get("time_field")
        if tname and tname in fields:
            raw = fields[tname]
            unit = self.cfg.get("time_unit") or ("s" if raw.dtype.kind == "f" else "ns")
            scale = {"s": 1e6, "ms": 1e3, "us": 1.0, "ns": 1e-3}.get(unit)
            if scale is None:
                raise EventDCError(f"lidar.time_unit must be s, ms, us or ns, got {unit!r}")
            times = raw.astype(np.float64) * scale
        return xyz[keep], ring[keep], None if times is None else times[keep]


# -- the builder -------------------------------------------------------------------------------
class _View:
    """The output view: K, size, and the maps that bring images and events into it."""

    def __init__(self, rig: Rig):
        out = rig.output
        if out["view"] == "event":
            base, self.R_img, self.t_img = rig.event_camera, rig.T_event_cam[:3, :3], rig.T_event_cam[:3, 3]
            self.R_ev = np.eye(3)
            self.T_view_lidar = rig.T_event_cam @ rig.T_cam_lidar
        else:
            base, self.R_img, self.t_img = rig.camera, np.eye(3), np.zeros(3)
            self.R_ev = rig.T_event_cam[:3, :3].T
            self.T_view_lidar = rig.T_cam_lidar
        w, h = base.width, base.height
        cw, ch = (int(v) for v in out["crop"]) if out["crop"] else (w, h)
        x0, y0 = centered_crop_box(w, h, cw, ch)
        self.K = base.K.copy()
        self.K[0, 2] -= x0
        self.K[1, 2] -= y0
        self.width, self.height = cw, ch
        self.event_map = rig.event_camera.point_map(self.R_ev, self.K)
        self.camera = rig.camera
        self.plane_depth_m = out.get("rgb_plane_depth_m")

    def rgb(self, image: np.ndarray) -> np.ndarray:
        return self.camera.remap_image(image, self.width, self.height, self.R_img, self.K, self.t_img,
                                       self.plane_depth_m)


def _connections(reader, rig: Rig, bag: Path) -> dict:
    have = {c.topic: c for c in reader.connections}
    listing = ", ".join(sorted(f"{c.topic} ({c.msgtype})" for c in reader.connections)) or "nothing"
    want = {"image": IMAGE_TYPES + COMPRESSED_TYPES, "events": EVENT_ARRAY_TYPES, "lidar": CLOUD_TYPES}
    conns = {}
    for role, types in want.items():
        topic = rig.topics[role]
        if topic not in have:
            raise EventDCError(f"no {role} topic {topic!r} in the bag (rig {rig.source}); the bag has: {listing}", bag)
        if have[topic].msgtype not in types:
            raise EventDCError(f"{role} topic {topic} has type {have[topic].msgtype}, expected "
                               f"{' or '.join(types[::2])}", bag)
        conns[role] = [c for c in reader.connections if c.topic == topic]
    topic = rig.triggers["topic"]
    if topic:
        if topic not in have:
            raise EventDCError(f"no trigger topic {topic!r} in the bag (rig {rig.source}); the bag has: {listing}", bag)
        conns["triggers"] = [c for c in reader.connections if c.topic == topic]
    return conns


def _open(bag: Path):
    from rosbags.highlevel import AnyReader

    if not bag.exists():
        raise EventDCError("bag not found", bag)
    try:
        reader = AnyReader([bag], default_typestore=dvs_typestore(ros2=bag.is_dir()))
        reader.open()
    except Exception as exc:  # rosbags raises its own reader errors
        raise EventDCError(f"not a readable ROS bag ({exc})", bag) from None
    return reader


def _span(ts) -> str:
    ts = [t for t in ts if t is not None]
    return f"[{min(ts)}, {max(ts)}] us" if len(ts) else "none"


def _image_times(image_stamps: list[int], rig: Rig, bag: Path, trigger_stamps: list[int]) -> tuple[list, int]:
    """The image times (trigger times when the rig has triggers; None: no trigger) and how many
    images have no trigger."""
    triggers = load_triggers(rig, bag, trigger_stamps)
    if triggers is None:
        return list(image_stamps), 0
    times = align_to_triggers(image_stamps, triggers, int(rig.triggers["max_dt_us"]))
    missing = sum(t is None for t in times)
    if missing == len(times):
        raise EventDCError(f"no image stamp lies within triggers.max_dt_us={rig.triggers['max_dt_us']} of a trigger: "
                           f"images {_span(image_stamps)}, triggers {_span(triggers.tolist())} (after "
                           f"clock_offset_us={rig.triggers['clock_offset_us']}); set triggers.clock_offset_us to "
                           "the bag clock minus the trigger clock", bag)
    return times, missing


def plan_samples(image_stamps: list[int | None], lidar_stamps: list[int], rig: Rig, bag: Path,
                 event_range: tuple[int, int] | None = None) -> dict[int, tuple[int, int]]:
    """image index -> (image time, scan index) for every image with a scan within max_sync_us
    (and, when ``event_range`` is given, an event window inside the recorded events). An image time
    of None (no trigger) gives no sample."""
    out = rig.output
    every, max_sync = max(1, int(out["every"])), int(out["max_sync_us"])
    lo, hi = (int(v) for v in out["event_window_us"])
    lidar_t = np.asarray(lidar_stamps, np.int64) + int(rig.lidar.get("time_offset_us") or 0)
    plan = {}
    for i, t in enumerate(image_stamps):
        if i % every or t is None or not len(lidar_t):
            continue
        t = int(t) + int(out["image_time_offset_us"])
        j = int(np.argmin(np.abs(lidar_t - t)))
        if abs(int(lidar_t[j]) - t) > max_sync:
            continue
        if event_range is not None and not (event_range[0] <= t + lo and t + hi <= event_range[1]):
            continue
        plan[i] = (t, j)
    if not plan:
        ev = f"; events {event_range[0]}..{event_range[1]} us" if event_range else ""
        raise EventDCError(f"timestamps do not overlap: images {_span(image_stamps)}, LiDAR {_span(lidar_stamps)}"
                           f"{ev}; no image has a scan within {max_sync} us"
                           f"{' and a complete event window' if event_range else ''}", bag)
    return plan


def _save_windows(bag: Path, rig: Rig, view: _View, store: EventWindowStore, todo: list[tuple[int, int]],
                  sequence: str) -> tuple[int | None, int | None]:
    """Stream the events once; save the window of every (t, index) in ``todo`` (sorted by t) that the
    recording covers completely. Returns the first and last event time."""
    lo, hi = (int(v) for v in rig.output["event_window_us"])
    first_t = last_t = None
    buffer: EventStream | None = None
    k = 0
    with tqdm(total=len(todo), desc=f"{sequence}: event windows", unit=" samples") as bar:
        for chunk in iter_rosbag(bag, topic=rig.topics["events"]):
            if (chunk.width, chunk.height) != (rig.event_camera.width, rig.event_camera.height):
                raise EventDCError(f"events come from a {chunk.width}x{chunk.height} sensor, the rig's event_camera "
                                   f"resolution is {rig.event_camera.width}x{rig.event_camera.height}", rig.source)
            if len(chunk) == 0:
                continue
            first_t = int(chunk.t[0]) if first_t is None else first_t
            last_t = int(chunk.t[-1])
            buffer = chunk if buffer is None else concatenate([buffer, chunk])
            while k < len(todo) and todo[k][0] + hi <= last_t:
                t, i = todo[k]
                if t + lo >= first_t:
                    window = remap_events(buffer.slice_time(t + lo, t + hi), view.event_map, view.width, view.height)
                    store.save(i, t + lo, t + hi, window)
                k += 1
                bar.update(1)
            # Keep only what later windows can still need.
            keep_from = todo[k][0] + lo if k < len(todo) else last_t + 1
            buffer = buffer.slice_time(keep_from, max(keep_from, last_t + 1))
    return first_t, last_t


def _index_bag(bag: Path, rig: Rig) -> tuple[list[int], list[int], list[int]]:
    """Pass 1: the stamps (µs) of every image, scan and trigger message."""
    reader = _open(bag)
    try:
        conns = _connections(reader, rig, bag)
        image_stamps, lidar_stamps, trigger_stamps = [], [], []
        for conn, _, raw in tqdm(reader.messages(connections=conns["image"] + conns["lidar"] + conns.get("triggers", [])),
                                 desc="index bag", unit=" msgs", leave=False):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == rig.topics["image"]:
                image_stamps.append(stamp_us(msg))
            elif conn.topic == rig.topics["lidar"]:
                lidar_stamps.append(stamp_us(msg))
            else:
                trigger_stamps.append(trigger_time_us(msg, conn.msgtype, f"{bag}:{conn.topic}"))
    finally:
        reader.close()
    return image_stamps, lidar_stamps, trigger_stamps


def _event_windows(bag: Path, rig: Rig, view: _View, writer, plan: dict, sequence: str,
                   image_times: list, lidar_stamps: list[int]) -> tuple[EventWindowStore, dict, int]:
    """Pass 2: the event window of every planned sample not saved yet. Returns the store, the plan
    of the samples that have a window, and how many planned samples the recording does not cover."""
    store = EventWindowStore(writer.dir)
    todo = sorted((t, i) for i, (t, _) in plan.items() if not store.has(i))
    first_t = last_t = None
    if todo:
        first_t, last_t = _save_windows(bag, rig, view, store, todo, sequence)
        if first_t is None:
            raise EventDCError(f"event topic {rig.topics['events']} holds no events", bag)
    plan = {i: v for i, v in plan.items() if store.has(i)}
    skipped = len(todo) - sum(1 for _, i in todo if store.has(i))
    if not plan:
        plan_samples(image_times, lidar_stamps, rig, bag, (first_t, last_t) if first_t is not None else None)
        raise EventDCError("no image has a complete event window", bag)
    return store, plan, skipped


class _SampleMaker:
    """Pass 3's per-sample work: an image and its scan -> rgb, sparse and GT in the view, written."""

    def __init__(self, bag: Path, rig: Rig, view: _View, writer, plan: dict, bar=None):
        self.bag, self.rig, self.view, self.writer, self.plan, self.bar = bag, rig, view, writer, plan, bar
        self.decode_scan = ScanDecoder(rig.lidar, f"{bag}:{rig.topics['lidar']}")
        self.step, self.offset = int(rig.lidar["sparse_beam_step"]), int(rig.lidar.get("sparse_beam_offset") or 0)
        self.window = int(rig.output["occlusion_window"])
        self.max_point_dt = int(rig.output.get("max_point_dt_us") or 0)
        self.written = 0

    def __call__(self, i: int, image_msg, image_type: str, scan_msg) -> None:
        view, window = self.view, self.window
        t, _ = self.plan[i]
        rgb = view.rgb(decode_image(image_msg, image_type, f"{self.bag}:{self.rig.topics['image']}"))
        xyz, ring, times = self.decode_scan(scan_msg)
        if self.max_point_dt and times is not None:
            # Point time = scan stamp + per-point offset; far from the image time it is out of sync.
            keep = np.abs(stamp_us(scan_msg) + times - t) <= self.max_point_dt
            xyz, ring = xyz[keep], ring[keep]
        pts = transform_points(xyz, view.T_view_lidar)
        gt = project_points(pts, view.K, view.height, view.width, occlusion_window=window)
        beam = project_points(pts, view.K, view.height, view.width, values=(ring + 1).astype(np.float32),
                              occlusion_window=window)
        keep_beam = (beam > 0) & (((beam.astype(np.int64) - 1) % self.step) == self.offset)
        self.writer.add_sample(i, rgb, np.where(keep_beam, gt, 0).astype(np.float32), gt, t)
        self.written += 1
        self.bar.update(1)


def _pair_messages(bag: Path, rig: Rig, plan: dict, writer, need_scan: dict[int, list[int]], make: _SampleMaker) -> None:
    """Pass 3's one read of the bag: each planned image meets its scan (whichever comes first waits)."""
    waiting_images: dict[int, object] = {}
    scans: dict[int, object] = {}
    reader = _open(bag)
    try:
        conns = _connections(reader, rig, bag)
        image_index = scan_index = -1
        for conn, _, raw in reader.messages(connections=conns["image"] + conns["lidar"]):
            if conn.topic == rig.topics["image"]:
                image_index += 1
                i = image_index
                if i not in plan or writer.has_sample(i):
                    continue
                j = plan[i][1]
                msg = reader.deserialize(raw, conn.msgtype)
                if j in scans:
                    make(i, msg, conn.msgtype, scans[j])
                    need_scan[j].remove(i)
                    if not need_scan[j]:
                        del scans[j]
                else:
                    waiting_images[i] = (msg, conn.msgtype)
            else:
                scan_index += 1
                j = scan_index
                if j not in need_scan:
                    continue
                msg = reader.deserialize(raw, conn.msgtype)
                for i in [i for i in need_scan[j] if i in waiting_images]:
                    make(i, *waiting_images.pop(i), msg)
                    need_scan[j].remove(i)
                if need_scan[j]:
                    scans[j] = msg
    finally:
        reader.close()


def build_rosbag(bag: str | os.PathLike, rig: Rig | str | os.PathLike, out: str | os.PathLike,
                 sequence: str | None = None, split: str = "train", max_samples: int | None = None) -> dict:
    """Build one sequence of the eventdc layout from a bag; returns counts. Resumes after a kill.

    Three passes over the bag: the stamps (:func:`_index_bag`, then the plan: image time, scan), the
    event windows (:func:`_event_windows`), then images and scans paired (:func:`_pair_messages`)."""
    bag = Path(bag)
    if not bag.exists():
        raise EventDCError("bag not found", bag)
    rig = rig if isinstance(rig, Rig) else load_rig(rig)
    sequence = sequence or bag.stem
    view = _View(rig)
    lo, hi = (int(v) for v in rig.output["event_window_us"])
    params = {"builder": "rosbag", "bag": str(bag.resolve()), "rig": rig.describe(), "max_samples": max_samples}
    meta = make_meta(f"rosbag:{rig.name}", view.width, view.height, (lo, hi),
                     sensors={sequence: {"rig": rig.name}}, generator={sequence: params})
    writer = DatasetWriter(out, meta).sequence(sequence, view.K, {"T_view_lidar": view.T_view_lidar})
    check_resume(writer.dir, params)

    image_stamps, lidar_stamps, trigger_stamps = _index_bag(bag, rig)
    image_times, untriggered = _image_times(image_stamps, rig, bag, trigger_stamps)
    plan = plan_samples(image_times, lidar_stamps, rig, bag)
    if max_samples is not None:
        plan = dict(list(plan.items())[:max_samples])
    if sequence_done(writer):
        done = [i for i in plan if writer.has_sample(i)]
        finish_dataset(out, meta, sequence, split, frame_keys(sequence, done))
        return {"sequence": sequence, "samples": len(done), "written": 0, "skipped_events": 0,
                "untriggered": untriggered}
    store, plan, skipped_events = _event_windows(bag, rig, view, writer, plan, sequence, image_times, lidar_stamps)

    need_scan: dict[int, list[int]] = {}
    for i, (_, j) in plan.items():
        if not writer.has_sample(i):
            need_scan.setdefault(j, []).append(i)
    make = _SampleMaker(bag, rig, view, writer, plan)  # checks the rig's LiDAR fields first
    total = sum(len(v) for v in need_scan.values())
    bar = make.bar = tqdm(total=total, desc=f"{sequence}: samples", unit=" samples")
    if total:
        _pair_messages(bag, rig, plan, writer, need_scan, make)
    bar.close()
    store.finish(writer, view.width, view.height)
    finish_dataset(out, meta, sequence, split, frame_keys(sequence, plan))
    return {"sequence": sequence, "samples": len(plan), "written": make.written, "skipped_events": skipped_events,
            "untriggered": untriggered, "elevation_beams": make.decode_scan.used_elevation}


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("rosbag", help="ROS1/ROS2 bag (camera, EventArray, PointCloud2) -> eventdc layout",
                              description="A ROS1/ROS2 bag (camera, dvs_msgs/EventArray, PointCloud2) -> an "
                                          "eventdc-layout dataset (docs/own-data.md).")
    p.add_argument("--bag", required=True, help="ROS1 .bag file or ROS2 bag folder")
    p.add_argument("--rig", required=True, help=f"rig.yaml (may start with 'preset: NAME'; presets: "
                                                f"{', '.join(presets())})")
    p.add_argument("--out", required=True, help="output dataset folder (created; a rerun resumes it, several "
                                                "bags may share it)")
    p.add_argument("--sequence", help="sequence name (default: the bag's name)")
    p.add_argument("--split", default="train", help="split of the output dataset: train, val or test")
    p.add_argument("--max-samples", type=positive_int, help="at most this many samples (default: all)")
    p.set_defaults(func=_cmd)


def _cmd(args) -> int:
    from eventdc.io import check_output

    check_output(args.out, "--out", folder=True, inputs={"--rig": args.rig}, datasets={"--bag": args.bag},
                 protect=False)
    stats = build_rosbag(args.bag, args.rig, args.out, args.sequence, args.split, args.max_samples)
    untriggered = f", {stats['untriggered']} images without a trigger" if stats["untriggered"] else ""
    print(f"{stats['sequence']}: {stats['samples']} samples ({stats['written']} written now, "
          f"{stats['skipped_events']} images without a complete event window{untriggered}) in {args.out}")
    return 0
