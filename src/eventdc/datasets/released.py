"""The released EventDC data: parallel folders of RGB, sparse depth, GT depth and event-frame images.

Assumed layout (every name configurable)::

    ROOT/[SPLIT/]rgb/<name>.png      8-bit colour image
    ROOT/[SPLIT/]sparse/<name>.png   uint16, depth x ``depth_scale`` (KITTI: 256), 0 = none
    ROOT/[SPLIT/]gt/<name>.png       uint16, same encoding
    ROOT/[SPLIT/]event/<name>.png    red/blue event frame: white background, blue = net ON,
                                     red = net OFF (the rendering of ``to_event_frame``)
    ROOT/[SPLIT/]motion/<name>.png   optional moving-object mask

``<name>`` may contain sub-folders (e.g. one per sequence); a sample is every file of the RGB
folder, matched by relative path and stem in the others (extensions may differ per folder).
Intrinsics are not part of the images: pass ``intrinsics`` (a 3x3 matrix, ``[fx, fy, cx, cy]``,
or a file holding 9 numbers or a YAML ``K``), or ``intrinsics_folder`` with one 9-number text
file per sample. The released data has no raw events, so ``events`` is the event frame itself:
``event_channels="rgb"`` gives the 3 x H x W image in [0, 1] (what the ``event_frame``
representation computes from raw events), ``"polarity"`` gives 2 x H x W masks (ON, OFF).
"""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np
import torch

from eventdc.datasets.external import RawSampleDataset
from eventdc.datasets.registry import register_dataset
from eventdc.errors import EventDCError
from eventdc.io import DEPTH_SCALE, read_mask, read_rgb, read_yaml

DEFAULT_FOLDERS = {"rgb": "rgb", "sparse": "sparse", "gt": "gt", "events": "event", "motion": "motion"}


class EventFrameImage:
    """An event-frame image carried through augmentation like an EventStream (crop, flip)."""

    def __init__(self, image: np.ndarray):
        self.image = image
        self.height, self.width = image.shape[:2]

    def __len__(self) -> int:
        return int((self.image != 255).any(axis=2).sum())

    def crop(self, x0: int, y0: int, width: int, height: int) -> "EventFrameImage":
        return EventFrameImage(self.image[y0:y0 + height, x0:x0 + width])

    def flip_x(self) -> "EventFrameImage":
        return EventFrameImage(np.ascontiguousarray(self.image[:, ::-1]))


def event_frame_tensor(channels: str):
    """The representation callable for event-frame images: ``rgb`` or ``polarity``."""
    if channels not in ("rgb", "polarity"):
        raise EventDCError(f"event_channels must be 'rgb' or 'polarity', got {channels!r}")

    def convert(frame: EventFrameImage, height: int, width: int) -> torch.Tensor:
        img = frame.image.astype(np.float32) / 255.0
        if channels == "rgb":
            out = img.transpose(2, 0, 1)
        else:
            r, g, b = img[..., 0], img[..., 1], img[..., 2]
            # Blue (0, 0, 1) is ON, red (1, 0, 0) is OFF; white and anti-aliased greys are neither.
            out = np.stack([(b - np.maximum(r, g)) > 0.5, (r - np.maximum(g, b)) > 0.5]).astype(np.float32)
        return torch.from_numpy(np.ascontiguousarray(out))

    return convert


def _read_depth_scaled(path: Path, scale: float) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise EventDCError("not a readable image" if path.is_file() else "file not found", path)
    if img.ndim != 2 or img.dtype not in (np.uint16, np.float32):
        raise EventDCError(f"depth must be a 1-channel uint16 (or float) image, got {img.dtype} {img.shape}", path)
    return img.astype(np.float32) / np.float32(scale)


def _intrinsics(value) -> np.ndarray:
    if isinstance(value, (str, os.PathLike)):
        path = Path(value)
        if path.suffix.lower() in (".yaml", ".yml"):
            data = read_yaml(path)
            value = data.get("K") if isinstance(data, dict) else None
            if value is None:
                raise EventDCError("no 'K' entry", path)
        else:
            if not path.is_file():
                raise EventDCError("intrinsics file not found", path)
            try:
                value = [float(v) for v in path.read_text().split()]
            except ValueError:
                raise EventDCError("expected 9 numbers (3x3 K, row-major)", path) from None
    arr = np.asarray(value, dtype=np.float64).ravel()
    if arr.size == 4:
        fx, fy, cx, cy = arr
        return np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]])
    if arr.size != 9:
        raise EventDCError(f"intrinsics must be 3x3 or [fx, fy, cx, cy], got {arr.size} numbers")
    return arr.reshape(3, 3)


@register_dataset("eventdc-released")
class ReleasedEventDCDataset(RawSampleDataset):
    """Folders of RGB, sparse, GT and event-frame images (see the module docstring)."""

    def __init__(self, root: str | os.PathLike, split: str | None = None, intrinsics=None,
                 intrinsics_folder: str | None = None, folders: dict | None = None,
                 extensions: dict | None = None, depth_scale: float = DEPTH_SCALE,
                 event_channels: str = "rgb", augment=None, seed: int = 0):
        super().__init__(event_frame_tensor(event_channels), augment, seed)
        self.root = Path(root) / split if split else Path(root)
        if not self.root.is_dir():
            raise EventDCError("released EventDC folder not found", self.root)
        self.folders = {**DEFAULT_FOLDERS, **(folders or {})}
        unknown = set(self.folders) - set(DEFAULT_FOLDERS)
        if unknown:
            raise EventDCError(f"unknown folder keys {sorted(unknown)} (use {sorted(DEFAULT_FOLDERS)})")
        self.ext = {k: ".png" for k in self.folders}
        self.ext.update({k: v if v.startswith(".") else "." + v for k, v in (extensions or {}).items()})
        self.depth_scale = float(depth_scale)
        if intrinsics is None and intrinsics_folder is None:
            raise EventDCError("the released images carry no intrinsics: pass intrinsics= (3x3, [fx, fy, cx, cy] "
                               "or a file) or intrinsics_folder=", self.root)
        self.K = None if intrinsics is None else _intrinsics(intrinsics)
        self.intrinsics_folder = intrinsics_folder
        rgb_dir = self.root / self.folders["rgb"]
        if not rgb_dir.is_dir():
            raise EventDCError(f"no RGB folder {self.folders['rgb']!r}", rgb_dir)
        self.names = sorted(str(p.relative_to(rgb_dir).with_suffix("")) for p in rgb_dir.rglob("*" + self.ext["rgb"]))
        if not self.names:
            raise EventDCError(f"no *{self.ext['rgb']} images", rgb_dir)
        for key in ("sparse", "gt", "events"):
            missing = [n for n in self.names if not self.path(key, n).is_file()]
            if missing:
                raise EventDCError(f"{len(missing)} of {len(self.names)} samples have no {key} file, e.g. "
                                   f"{self.path(key, missing[0])}", self.root / self.folders[key])
        self.has_motion = (self.root / self.folders["motion"]).is_dir()

    def path(self, key: str, name: str) -> Path:
        return self.root / self.folders[key] / (name + self.ext[key])

    def __len__(self) -> int:
        return len(self.names)

    def raw(self, index: int) -> dict:
        name = self.names[index]
        rgb = read_rgb(self.path("rgb", name))
        H, W = rgb.shape[:2]
        out = {"rgb": rgb, "sparse": _read_depth_scaled(self.path("sparse", name), self.depth_scale),
               "gt": _read_depth_scaled(self.path("gt", name), self.depth_scale),
               "events": EventFrameImage(read_rgb(self.path("events", name)))}
        for key in ("sparse", "gt", "events"):
            shape = out[key].image.shape[:2] if key == "events" else out[key].shape
            if shape != (H, W):
                raise EventDCError(f"{key} is {shape[1]}x{shape[0]} but rgb is {W}x{H}", self.path(key, name))
        motion_path = self.path("motion", name)
        out["motion"] = read_mask(motion_path) if self.has_motion and motion_path.is_file() else None
        if self.K is not None:
            K = self.K.copy()
        else:
            K = _intrinsics(self.root / self.intrinsics_folder / (name + ".txt"))
        seq, _, _ = name.rpartition("/")
        out.update(K=K, timestamp_us=0, sequence=seq or "released", index=index)
        return out
