"""KITTI: the raw recordings (images, velodyne, calibration) and the depth-completion (DC) benchmark.

Official trees, as unpacked from the KITTI downloads::

    RAW/2011_09_26/calib_cam_to_cam.txt, calib_velo_to_cam.txt
    RAW/2011_09_26/2011_09_26_drive_0001_sync/image_02/data/0000000005.png, image_02/timestamps.txt
    RAW/2011_09_26/2011_09_26_drive_0001_sync/velodyne_points/data/0000000005.bin
    DC/{train,val}/2011_09_26_drive_0001_sync/proj_depth/{velodyne_raw,groundtruth}/image_02/0000000005.png
    DC/depth_selection/val_selection_cropped/{image,velodyne_raw,groundtruth_depth,intrinsics}/...
    DC/depth_selection/test_depth_completion_anonymous/{image,velodyne_raw,intrinsics}/0000000000.png

KITTI has no event camera: the loader returns an empty event window (build SemiSyn for events).
"""

from __future__ import annotations

import os
import re
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from eventdc.datasets.external import RawSampleDataset, crop_raw
from eventdc.datasets.registry import register_dataset
from eventdc.errors import EventDCError
from eventdc.events.stream import EventStream
from eventdc.io import read_depth, read_rgb

CAMERAS = ("image_02", "image_03")
_DRIVE = re.compile(r"^(\d{4}_\d{2}_\d{2})_drive_\d{4}_sync$")


def read_calib_file(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """``key: v1 v2 ...`` lines of a KITTI calibration file; non-numeric lines (calib_time) skipped."""
    path = Path(path)
    if not path.is_file():
        raise EventDCError("calibration file not found", path)
    out = {}
    for line in path.read_text().splitlines():
        key, sep, rest = line.partition(":")
        if not sep:
            continue
        try:
            out[key.strip()] = np.array([float(v) for v in rest.split()], np.float64)
        except ValueError:
            continue
    return out


def _entry(calib: dict, key: str, size: int, path: Path) -> np.ndarray:
    if key not in calib:
        raise EventDCError(f"no {key!r} entry (is this a KITTI calibration file?)", path)
    if calib[key].size != size:
        raise EventDCError(f"{key} has {calib[key].size} values, expected {size}", path)
    return calib[key]


def kitti_camera(date_dir: str | os.PathLike, camera: str = "image_02") -> tuple[np.ndarray, np.ndarray]:
    """(K, T_cam_velo) of a rectified KITTI camera: ``K`` 3x3 and the 4x4 velodyne -> camera transform.

    KITTI projects a velodyne point X with ``P_rect_0i @ R_rect_00 @ T_velo_to_cam @ X``; P_rect
    is K [I | t], so the camera frame is ``[I | t] @ R_rect_00 @ T_velo_to_cam``.
    """
    date_dir = Path(date_dir)
    if camera not in CAMERAS + ("image_00", "image_01"):
        raise EventDCError(f"unknown KITTI camera {camera!r} (image_00 .. image_03)")
    c2c_path, v2c_path = date_dir / "calib_cam_to_cam.txt", date_dir / "calib_velo_to_cam.txt"
    c2c, v2c = read_calib_file(c2c_path), read_calib_file(v2c_path)
    P = _entry(c2c, f"P_rect_{camera[-2:]}", 12, c2c_path).reshape(3, 4)
    R_rect = np.eye(4)
    R_rect[:3, :3] = _entry(c2c, "R_rect_00", 9, c2c_path).reshape(3, 3)
    T_velo = np.eye(4)
    T_velo[:3, :3] = _entry(v2c, "R", 9, v2c_path).reshape(3, 3)
    T_velo[:3, 3] = _entry(v2c, "T", 3, v2c_path)
    K = P[:, :3].copy()
    shift = np.eye(4)
    shift[:3, 3] = np.linalg.solve(K, P[:, 3])
    return K, shift @ R_rect @ T_velo


def read_velodyne_bin(path: str | os.PathLike) -> np.ndarray:
    """A KITTI velodyne scan: (N, 4) float32 x, y, z [m], reflectance."""
    path = Path(path)
    if not path.is_file():
        raise EventDCError("velodyne scan not found", path)
    data = np.fromfile(path, dtype=np.float32)
    if data.size % 4:
        raise EventDCError(f"size {path.stat().st_size} bytes is not a whole number of 16-byte points "
                           "(truncated?)", path)
    return data.reshape(-1, 4)


def parse_kitti_time(text: str) -> int:
    """``2011-09-26 13:02:25.964389445`` -> microseconds since the epoch (KITTI stamps are UTC)."""
    date, _, frac = text.strip().partition(".")
    base = datetime.strptime(date, "%Y-%m-%d %H:%M:%S").replace(tzinfo=timezone.utc)
    return int(base.timestamp()) * 1_000_000 + int((frac + "000000")[:6])


def read_kitti_timestamps(path: str | os.PathLike) -> np.ndarray:
    path = Path(path)
    if not path.is_file():
        raise EventDCError("timestamps file not found", path)
    out = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if line.strip():
            try:
                out.append(parse_kitti_time(line))
            except ValueError:
                raise EventDCError(f"line {n}: expected 'YYYY-MM-DD HH:MM:SS.fffffffff', got {line!r}",
                                   path) from None
    return np.asarray(out, np.int64)


class KittiRawDrive:
    """One ``DATE/DATE_drive_NNNN_sync`` folder of KITTI raw."""

    def __init__(self, raw_root: str | os.PathLike, drive: str):
        m = _DRIVE.match(drive)
        if not m:
            raise EventDCError(f"not a KITTI drive name: {drive!r} (expected DATE_drive_NNNN_sync)")
        self.date_dir = Path(raw_root) / m.group(1)
        self.dir = self.date_dir / drive
        if not self.dir.is_dir():
            raise EventDCError("KITTI raw drive not found", self.dir)
        self.drive = drive
        self._stamps: dict[str, np.ndarray] = {}

    def image_path(self, camera: str, frame: int) -> Path:
        return self.dir / camera / "data" / f"{frame:010d}.png"

    def velodyne_path(self, frame: int) -> Path:
        return self.dir / "velodyne_points" / "data" / f"{frame:010d}.bin"

    def timestamps(self, camera: str) -> np.ndarray:
        if camera not in self._stamps:
            self._stamps[camera] = read_kitti_timestamps(self.dir / camera / "timestamps.txt")
        return self._stamps[camera]

    def timestamp(self, camera: str, frame: int) -> int:
        stamps = self.timestamps(camera)
        if not 0 <= frame < len(stamps):
            raise EventDCError(f"frame {frame} has no timestamp ({len(stamps)} lines)",
                               self.dir / camera / "timestamps.txt")
        return int(stamps[frame])

    def camera(self, camera: str) -> tuple[np.ndarray, np.ndarray]:
        return kitti_camera(self.date_dir, camera)


def kitti_dc_frames(dc_root: str | os.PathLike, split: str, cameras=CAMERAS) -> list[tuple[str, str, int]]:
    """(drive, camera, frame) of every sample of a DC ``train`` or ``val`` split that has GT."""
    base = Path(dc_root) / split
    if not base.is_dir():
        raise EventDCError(f"no KITTI depth-completion split folder {split!r}", base)
    out = []
    for drive_dir in sorted(p for p in base.iterdir() if p.is_dir()):
        for cam in cameras:
            gt_dir = drive_dir / "proj_depth" / "groundtruth" / cam
            for png in sorted(gt_dir.glob("*.png")):
                out.append((drive_dir.name, cam, int(png.stem)))
    if not out:
        raise EventDCError(f"no proj_depth/groundtruth/{{{','.join(cameras)}}}/*.png under any drive", base)
    return out


@register_dataset("kitti-dc")
class KittiDCDataset(RawSampleDataset):
    """The KITTI depth-completion benchmark as samples of the common dict.

    ``split``: ``train`` / ``val`` (RGB and calibration come from ``raw_root``, or from
    ``DRIVE/image_0X/data`` inside the DC drive folder), ``val_selection`` (the 1000 cropped
    validation frames, with their intrinsics files) or ``test`` (no GT: ``gt`` is all zeros).
    ``crop`` = (height, width), bottom-centred (e.g. (352, 1216), the usual KITTI crop).
    """

    def __init__(self, root: str | os.PathLike, split: str = "train", raw_root: str | os.PathLike | None = None,
                 cameras=CAMERAS, crop: tuple[int, int] | None = None, representation="voxel",
                 augment=None, seed: int = 0):
        super().__init__(representation, augment, seed)
        self.root = Path(root)
        self.raw_root = Path(raw_root) if raw_root is not None else None
        self.split, self.crop = split, crop
        selection = {"val_selection": "val_selection_cropped", "test": "test_depth_completion_anonymous"}
        if split in selection:
            self.sel_dir = self.root / "depth_selection" / selection[split]
            image_dir = self.sel_dir / "image"
            if not image_dir.is_dir():
                raise EventDCError("KITTI depth_selection image folder not found", image_dir)
            self.items = sorted(p.name for p in image_dir.glob("*.png"))
            if not self.items:
                raise EventDCError("no images", image_dir)
        elif split in ("train", "val"):
            if self.raw_root is None:
                raise EventDCError("KITTI DC train/val needs raw_root (the KITTI raw tree, for RGB and "
                                   "calibration)", self.root)
            self.sel_dir = None
            self.items = kitti_dc_frames(self.root, split, tuple(cameras))
        else:
            raise EventDCError(f"unknown KITTI DC split {split!r} (train, val, val_selection, test)")
        self._drives: dict[str, KittiRawDrive] = {}

    def __len__(self) -> int:
        return len(self.items)

    def drive(self, name: str) -> KittiRawDrive:
        if name not in self._drives:
            self._drives[name] = KittiRawDrive(self.raw_root, name)
        return self._drives[name]

    def _selection_sample(self, name: str, index: int) -> dict:
        d = self.sel_dir
        rgb = read_rgb(d / "image" / name)
        H, W = rgb.shape[:2]
        sparse = read_depth(d / "velodyne_raw" / name.replace("_image_", "_velodyne_raw_", 1))
        gt = (read_depth(d / "groundtruth_depth" / name.replace("_image_", "_groundtruth_depth_", 1))
              if (d / "groundtruth_depth").is_dir() else np.zeros((H, W), np.float32))
        k_path = d / "intrinsics" / (Path(name).stem + ".txt")
        if not k_path.is_file():
            raise EventDCError("intrinsics file not found", k_path)
        try:
            K = np.array([float(v) for v in k_path.read_text().split()], np.float64).reshape(3, 3)
        except ValueError:
            raise EventDCError("expected 9 numbers (a 3x3 K, row-major)", k_path) from None
        return {"rgb": rgb, "sparse": sparse, "gt": gt, "motion": None, "events": EventStream.empty(W, H),
                "K": K, "timestamp_us": 0, "sequence": self.split, "index": index}

    def raw(self, index: int) -> dict:
        if self.sel_dir is not None:
            sample = self._selection_sample(self.items[index], index)
        else:
            drive_name, cam, frame = self.items[index]
            dc = self.root / self.split / drive_name / "proj_depth"
            name = f"{frame:010d}.png"
            inner = self.root / self.split / drive_name / cam / "data" / name
            drive = self.drive(drive_name)
            rgb = read_rgb(inner if inner.is_file() else drive.image_path(cam, frame))
            H, W = rgb.shape[:2]
            K, _ = drive.camera(cam)
            stamp_file = drive.dir / cam / "timestamps.txt"
            sample = {"rgb": rgb, "sparse": read_depth(dc / "velodyne_raw" / cam / name),
                      "gt": read_depth(dc / "groundtruth" / cam / name), "motion": None,
                      "events": EventStream.empty(W, H), "K": K,
                      "timestamp_us": drive.timestamp(cam, frame) if stamp_file.is_file() else 0,
                      "sequence": f"{drive_name}/{cam}", "index": frame}
        for key in ("sparse", "gt"):
            if sample[key].shape != sample["rgb"].shape[:2]:
                raise EventDCError(f"{key} is {sample[key].shape[::-1]} but the image is "
                                   f"{sample['rgb'].shape[1::-1]} (sample {index})", self.root)
        return crop_raw(sample, self.crop, anchor="bottom")
