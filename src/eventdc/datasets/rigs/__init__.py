"""Sensor-rig descriptions for ``eventdc build rosbag``: topics, calibration, output geometry.

A rig.yaml (see docs/own-data.md) may start with ``preset: NAME``; the preset file in this folder
supplies defaults that the rig.yaml overrides key by key.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from eventdc.datasets.camera import Camera
from eventdc.errors import EventDCError
from eventdc.io import read_yaml

PRESET_DIR = Path(__file__).resolve().parent
VIEWS = ("event", "camera")
DEFAULTS = {
    "lidar": {"beams": 128, "sparse_beam_step": 8, "sparse_beam_offset": 0, "ring_field": "ring",
              "time_field": None, "time_unit": None, "min_range_m": 0.0, "max_range_m": 0.0,
              "time_offset_us": 0},
    "output": {"view": "event", "crop": None, "event_window_us": [-15000, 15000], "occlusion_window": 7,
               "max_sync_us": 50000, "image_time_offset_us": 0, "every": 1,
               "max_point_dt_us": 0, "rgb_plane_depth_m": None},
    # Hardware triggers of the colour camera's exposures, recorded by the event camera: a bag topic or
    # the event camera's own file. None of them: the image header stamps are the image times.
    "triggers": {"topic": None, "file": None, "channel": 0, "edge": "rising", "clock_offset_us": 0,
                 "max_dt_us": 20000},
}
TRIGGER_EDGES = {"rising": True, "falling": False, "both": None}


def presets() -> list[str]:
    return sorted(p.stem for p in PRESET_DIR.glob("*.yaml"))


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _pose(value, name: str, path: Path) -> np.ndarray:
    try:
        T = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise EventDCError(f"extrinsics.{name} is not a numeric matrix", path) from None
    if T.shape == (3, 4):
        T = np.vstack([T, [0, 0, 0, 1]])
    if T.shape != (4, 4):
        raise EventDCError(f"extrinsics.{name} must be 4x4 (or 3x4), got shape {T.shape}", path)
    R = T[:3, :3]
    if not np.isfinite(T).all() or not np.allclose(R @ R.T, np.eye(3), atol=1e-3) or np.linalg.det(R) < 0:
        raise EventDCError(f"extrinsics.{name} has no rotation in its top-left 3x3 (R R^T != I or det < 0)", path)
    if not np.allclose(T[3], [0, 0, 0, 1]):
        raise EventDCError(f"extrinsics.{name} last row must be [0, 0, 0, 1]", path)
    return T


def _camera(node, name: str, path: Path) -> Camera:
    if not isinstance(node, dict):
        raise EventDCError(f"no '{name}' section (intrinsics, resolution, distortion)", path)
    try:
        w, h = (int(v) for v in node["resolution"])
        return Camera.from_intrinsics(node["intrinsics"], w, h, node.get("distortion", ()),
                                      node.get("distortion_model", "radtan"))
    except EventDCError as exc:  # (a ValueError too: catch it first)
        raise EventDCError(f"{name}: {exc.reason}", path) from None
    except (KeyError, TypeError, ValueError) as exc:
        raise EventDCError(f"{name} needs intrinsics [fx, fy, cx, cy] and resolution [w, h] ({exc})", path) from None


def _triggers(node, path: Path) -> dict:
    """The checked ``triggers`` section; a relative ``file`` is relative to the rig file's folder."""
    node = {} if node is None else node
    if not isinstance(node, dict):
        raise EventDCError(f"triggers must be a mapping (topic or file, channel, edge, ...), got {node!r}", path)
    unknown = sorted(set(node) - set(DEFAULTS["triggers"]))
    if unknown:
        raise EventDCError(f"triggers has unknown keys {unknown} (known: {', '.join(DEFAULTS['triggers'])})", path)
    out = {**DEFAULTS["triggers"], **node}
    if out["topic"] and out["file"]:
        raise EventDCError("triggers takes a topic or a file, not both", path)
    if out["edge"] not in TRIGGER_EDGES:
        raise EventDCError(f"triggers.edge must be one of {', '.join(TRIGGER_EDGES)}, got {out['edge']!r}", path)
    for key, low in (("channel", 0), ("max_dt_us", 1)):
        if not isinstance(out[key], int) or isinstance(out[key], bool) or out[key] < low:
            raise EventDCError(f"triggers.{key} must be an integer >= {low}, got {out[key]!r}", path)
    if not isinstance(out["clock_offset_us"], int) or isinstance(out["clock_offset_us"], bool):
        raise EventDCError(f"triggers.clock_offset_us must be an integer (us), got {out['clock_offset_us']!r}", path)
    if out["file"]:
        file = Path(out["file"]).expanduser()
        out["file"] = str(file if file.is_absolute() else (path.parent / file).resolve())
    return out


@dataclass
class Rig:
    name: str
    topics: dict
    camera: Camera
    event_camera: Camera
    T_cam_lidar: np.ndarray
    T_event_cam: np.ndarray
    lidar: dict = field(default_factory=dict)
    output: dict = field(default_factory=dict)
    source: str = ""
    triggers: dict = field(default_factory=lambda: dict(DEFAULTS["triggers"]))

    def describe(self) -> dict:
        """Everything about the rig, as plain data (stored in meta.yaml and calib.yaml)."""
        cam = lambda c: {"K": c.K.tolist(), "resolution": [c.width, c.height], "distortion": c.dist.tolist(),
                         "distortion_model": c.model}
        return {"name": self.name, "topics": dict(self.topics), "camera": cam(self.camera),
                "event_camera": cam(self.event_camera), "T_cam_lidar": self.T_cam_lidar.tolist(),
                "T_event_cam": self.T_event_cam.tolist(), "lidar": dict(self.lidar), "output": dict(self.output),
                "triggers": dict(self.triggers)}


def load_rig(path: str | os.PathLike) -> Rig:
    """Read and check a rig.yaml (or a bare preset name, which then lacks calibration and fails)."""
    path = Path(path)
    if not path.exists() and str(path) in presets():
        raise EventDCError(f"{path} is a preset without calibration: write a rig.yaml with 'preset: {path}' and "
                           "camera, event_camera and extrinsics sections (docs/own-data.md)")
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise EventDCError("a rig file must be a YAML mapping", path)
    cfg = {k: dict(v) for k, v in DEFAULTS.items()}
    name = data.get("preset")
    if name is not None:
        if name not in presets():
            raise EventDCError(f"unknown rig preset {name!r} (available: {', '.join(presets())})", path)
        cfg = _merge(cfg, read_yaml(PRESET_DIR / f"{name}.yaml"))
    cfg = _merge(cfg, {k: v for k, v in data.items() if k != "preset"})
    topics = cfg.get("topics") or {}
    missing = [t for t in ("image", "events", "lidar") if not topics.get(t)]
    if missing:
        raise EventDCError(f"topics lacks {', '.join(missing)} (image, events, lidar topic names)", path)
    ext = cfg.get("extrinsics") or {}
    for key in ("T_cam_lidar", "T_event_cam"):
        if key not in ext:
            raise EventDCError(f"extrinsics lacks {key} (4x4: {'LiDAR -> camera' if key == 'T_cam_lidar' else 'camera -> event camera'})", path)
    out = cfg["output"]
    if out["view"] not in VIEWS:
        raise EventDCError(f"output.view must be one of {VIEWS}, got {out['view']!r}", path)
    lo, hi = (int(v) for v in out["event_window_us"])
    if hi <= lo:
        raise EventDCError(f"output.event_window_us must be [start, end] with end > start, got {[lo, hi]}", path)
    plane = out.get("rgb_plane_depth_m")
    if plane is not None and not (isinstance(plane, (int, float)) and plane > 0):
        raise EventDCError(f"output.rgb_plane_depth_m must be a positive number of metres or null, got {plane!r}", path)
    lid = cfg["lidar"]
    if int(lid["sparse_beam_step"]) < 1 or int(lid["beams"]) < 1:
        raise EventDCError("lidar.beams and lidar.sparse_beam_step must be >= 1", path)
    if out["crop"] is not None and (len(out["crop"]) != 2 or min(int(v) for v in out["crop"]) <= 0):
        raise EventDCError(f"output.crop must be [width, height], got {out['crop']}", path)
    triggers = _triggers(cfg["triggers"], path)
    return Rig(name=str(cfg.get("name") or name or path.stem), topics=topics, triggers=triggers,
               camera=_camera(cfg.get("camera"), "camera", path),
               event_camera=_camera(cfg.get("event_camera"), "event_camera", path),
               T_cam_lidar=_pose(ext["T_cam_lidar"], "T_cam_lidar", path),
               T_event_cam=_pose(ext["T_event_cam"], "T_event_cam", path), lidar=lid, output=out, source=str(path))
