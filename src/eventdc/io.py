"""File I/O shared by every module: atomic writes, depth/RGB/mask PNGs, YAML.

Depth PNGs follow the KITTI convention: uint16, metres x 256, 0 = invalid.
"""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
import time
from pathlib import Path
from typing import Any, Iterator

import cv2
import numpy as np
import yaml

from eventdc.errors import EventDCError

DEPTH_SCALE = 256.0  # KITTI: stored value = metres * 256
# mkstemp makes private (0600) files; finished files get the mode open() would give them.
_UMASK = os.umask(0o022)
os.umask(_UMASK)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path in the target's folder; rename it onto ``path`` only on success.

    A reader never sees a half-written file: either the old file, or the complete new one.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp" + path.suffix, dir=path.parent)
    except OSError as exc:
        raise EventDCError(f"cannot write here ({exc.strerror or exc})", path) from None
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.chmod(tmp_path, 0o666 & ~_UMASK)
        try:
            os.replace(tmp_path, path)
        except OSError as exc:  # e.g. the target is a folder
            raise EventDCError(f"cannot write here ({exc.strerror or exc})", path) from None
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


# -- outputs ------------------------------------------------------------------------------------
# What an output may not replace without --force: files of these kinds, and eventdc datasets.
CHECKPOINT_SUFFIXES = (".pt", ".pth", ".ckpt")
EVENT_FILE_SUFFIXES = (".h5", ".hdf5", ".raw", ".dat", ".aedat4", ".bag")

PathArg = str | os.PathLike | None


def _is_checkpoint(path: Path) -> bool:
    if path.suffix.lower() in CHECKPOINT_SUFFIXES:
        return True
    import zipfile  # torch.save writes a zip whose members sit under one folder with data.pkl

    try:
        with zipfile.ZipFile(path) as z:
            return any(n.endswith("/data.pkl") for n in z.namelist()[:64])
    except (OSError, zipfile.BadZipFile):
        return False


def _dataset_around(path: Path) -> Path | None:
    """The eventdc dataset (a folder with meta.yaml) that is ``path`` or holds it, if any."""
    for folder in (path, *path.parents):
        if (folder / "meta.yaml").is_file():
            return folder
    return None


def _same(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet)
        return a.resolve() == b.resolve()


def check_output(path: str | os.PathLike, flag: str, *, folder: bool = False, suffixes: tuple[str, ...] = (),
                 inputs: dict[str, PathArg] | None = None, datasets: dict[str, PathArg] | None = None,
                 protect: bool = True, force: bool = False) -> Path:
    """Check an output before any work is done; returns it as a Path (nothing is created).

    Refused, each with a one-line :class:`EventDCError` naming the path: an extension not in
    ``suffixes`` (the extension decides the format); the same file or folder as any of ``inputs`` or
    ``datasets`` (``{flag: path}``); a path inside one of the ``datasets`` folders (it would change
    that input); with ``protect`` and without ``force``, replacing a checkpoint, an event recording,
    or anything in an eventdc dataset (``meta.yaml``); a file where a folder is needed or the
    reverse; a place that cannot be created or written (the ``OSError``'s reason).
    """
    out = Path(path)
    if suffixes and out.suffix.lower() not in suffixes:
        raise EventDCError(f"{flag} must end in {' or '.join(suffixes)} (the extension decides the format), "
                           f"got {out.suffix or 'no extension'!r}", out)
    for kind, named in (("input", inputs or {}), ("dataset", datasets or {})):
        for in_flag, ref in named.items():
            if ref is not None and _same(out, Path(ref)):
                raise EventDCError(f"{flag} is the same path as the {kind} of {in_flag}: the output would "
                                   "replace it; write it elsewhere", out)
    for in_flag, ref in (datasets or {}).items():
        if ref is not None and Path(ref).is_dir() and out.resolve().is_relative_to(Path(ref).resolve()):
            raise EventDCError(f"{flag} lies inside the folder of {in_flag} ({ref}), which this command "
                               "reads: the output would change it; write it elsewhere", out)
    # is_file(), not "exists() and not is_dir()": a folder another prober removes between those two reads as a file
    if folder and out.is_file():
        raise EventDCError(f"{flag} must be a folder, but this is a file", out)
    if not folder and out.is_dir():
        raise EventDCError(f"{flag} must be a file, but this is a folder", out)
    if protect and not force:
        what = None
        if not folder and out.is_file():
            what = ("a checkpoint" if _is_checkpoint(out) else
                    "an event recording" if out.suffix.lower() in EVENT_FILE_SUFFIXES else None)
        if what is None and (folder or out.exists()):
            dataset = _dataset_around(out)
            what = None if dataset is None else ("an eventdc dataset" if dataset == out else
                                                 f"inside the eventdc dataset {dataset}")
        if what:
            raise EventDCError(f"{flag} exists and is {what}: pass --force to overwrite it", out)
    _probe_writable(out if folder else out.parent, flag, out)
    return out


# Tries of the probe when another process removes the folder under it (see _probe_writable).
PROBE_TRIES = 32


def _probe_writable(folder: Path, flag: str, out: Path) -> None:
    """Create ``folder`` (and what is missing above it) and a file in it, then remove what was made:
    a refused command leaves nothing behind, and the writer later creates the folders itself.

    Safe when several processes probe one new folder at once (torchrun's ranks, ``synth --shard``
    jobs): a folder another process made meanwhile is used, not counted as made here, and a folder
    another process removed meanwhile is made again (each prober removes only what it made, once, so
    the tries needed grow with the number of probers at one moment, not without bound). Then a folder
    may stay behind, empty, when one prober's file was still in it as its maker removed it."""
    existing = next(p for p in (folder, *folder.parents) if p.exists())
    if existing.is_file():
        raise EventDCError(f"cannot create {flag}: {existing} is a file, not a folder", out)
    made: list[Path] = []
    try:
        for attempt in range(PROBE_TRIES):
            try:
                _make_missing(folder, made)
                fd, probe = tempfile.mkstemp(prefix=".eventdc-write-test.", dir=folder)
                break
            except FileNotFoundError:
                if attempt == PROBE_TRIES - 1:
                    raise
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise EventDCError(f"cannot write {flag} here ({exc.strerror or exc})", out) from None
    finally:
        for p in reversed(made):  # deepest first; one that another process is using stays
            try:
                p.rmdir()
            except OSError:
                pass


def _make_missing(folder: Path, made: list[Path]) -> None:
    """Create ``folder`` and the missing folders above it, adding to ``made`` those this call created."""
    for p in reversed([p for p in (folder, *folder.parents) if not p.exists()]):
        try:
            p.mkdir()
            made.append(p)
        except FileExistsError:  # another process made it meanwhile: use it, do not remove it later
            pass


# The temporary names atomic_path makes: ".NAME." + mkstemp's 8 random characters + ".tmp" + suffix.
_TEMP_NAME = re.compile(r"^\..+\.[a-z0-9_]{8}\.tmp(\.[^.]*)?$")

# A temporary file this old has no live writer: every atomic write here takes seconds at most.
STALE_TEMP_S = 3600


def remove_stale_temps(root: str | os.PathLike, max_age_s: float = STALE_TEMP_S) -> int:
    """Delete the temporary files that :func:`atomic_path` left anywhere under ``root`` when its
    process was killed (SIGKILL skips the cleanup), if not modified for ``max_age_s``: younger ones
    may belong to a writer still running, e.g. another shard writing the same dataset. They are
    hidden and never read, so this only frees their disk space. Returns how many were deleted."""
    root = Path(root)
    if not root.is_dir():
        return 0
    cutoff, removed = time.time() - max_age_s, 0
    for path in root.rglob(".*.tmp*"):
        try:
            if _TEMP_NAME.match(path.name) and path.is_file() and path.stat().st_mtime < cutoff:
                path.unlink()
                removed += 1
        except FileNotFoundError:  # removed meanwhile by its writer or another cleaner
            pass
    return removed


def write_text(path: str | os.PathLike, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_yaml(path: str | os.PathLike, data: Any) -> None:
    write_text(path, yaml.safe_dump(data, sort_keys=False))


def read_yaml(path: str | os.PathLike) -> Any:
    path = Path(path)
    if not path.is_file():
        raise EventDCError("file not found", path)
    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise EventDCError(f"invalid YAML ({str(exc).splitlines()[0]})", path) from None


def _write_png(path: str | os.PathLike, image: np.ndarray) -> None:
    with atomic_path(path) as tmp:  # the temp name keeps the .png suffix cv2 needs
        if not cv2.imwrite(str(tmp), image):
            raise EventDCError("could not encode PNG", path)


def read_png(path: str | os.PathLike) -> np.ndarray:
    """Any PNG as stored (8 or 16 bit, any channels); missing or unreadable files name the path."""
    path = Path(path)
    if not path.is_file():
        raise EventDCError("file not found", path)
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise EventDCError("not a readable image (truncated or not a PNG)", path)
    return image


def depth_to_png16(depth_m: np.ndarray) -> np.ndarray:
    """Metres (float, 0 or non-finite = invalid) to the uint16 KITTI encoding, rounded to 1/256 m."""
    depth = np.asarray(depth_m, dtype=np.float64)
    valid = np.isfinite(depth) & (depth > 0)
    encoded = np.zeros(depth.shape, dtype=np.uint16)
    # Clip rather than wrap: a far point must not come back as a near one.
    encoded[valid] = np.clip(np.round(depth[valid] * DEPTH_SCALE), 1, 65535).astype(np.uint16)
    return encoded


def write_depth(path: str | os.PathLike, depth_m: np.ndarray) -> None:
    """Write an H x W depth map in metres as a KITTI uint16 PNG (atomically)."""
    depth = np.asarray(depth_m)
    if depth.ndim != 2:
        raise EventDCError(f"depth must be H x W, got shape {depth.shape}", path)
    _write_png(path, depth_to_png16(depth))


def read_depth(path: str | os.PathLike) -> np.ndarray:
    """Read a KITTI uint16 depth PNG as float32 metres (0 = invalid)."""
    image = read_png(path)
    if image.dtype != np.uint16:
        raise EventDCError(
            f"depth PNG must be 16-bit (metres x 256), got {image.dtype} "
            "(an 8-bit image cannot hold depth)", path)
    if image.ndim != 2:
        raise EventDCError(f"depth PNG must have one channel, got {image.shape[2]}", path)
    return image.astype(np.float32) / DEPTH_SCALE


def write_rgb(path: str | os.PathLike, rgb: np.ndarray) -> None:
    """Write an H x W x 3 uint8 RGB image as PNG (atomically)."""
    rgb = np.asarray(rgb)
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise EventDCError(f"RGB must be H x W x 3 uint8, got {rgb.dtype} {rgb.shape}", path)
    _write_png(path, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))


def read_rgb(path: str | os.PathLike) -> np.ndarray:
    """Read an 8-bit PNG as H x W x 3 uint8 RGB (grey images are replicated)."""
    image = read_png(path)
    if image.dtype != np.uint8:
        raise EventDCError(f"RGB image must be 8-bit, got {image.dtype}", path)
    if image.ndim == 2:
        return np.repeat(image[:, :, None], 3, axis=2)
    if image.shape[2] == 4:
        image = image[:, :, :3]
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


# KITTI's optical-flow PNG: uint16 channels R, G, B = u * 64 + 2^15, v * 64 + 2^15, valid (0 / 1).
FLOW_SCALE = 64.0
FLOW_OFFSET = 2 ** 15


def write_flow(path: str | os.PathLike, flow: np.ndarray, valid: np.ndarray) -> None:
    """Write an H x W x 2 image motion (px) as a KITTI flow PNG (1/64 px, +-512 px; atomically)."""
    flow, valid = np.asarray(flow, dtype=np.float64), np.asarray(valid, dtype=bool)
    if flow.ndim != 3 or flow.shape[2] != 2 or valid.shape != flow.shape[:2]:
        raise EventDCError(f"flow must be H x W x 2 with an H x W validity, got {flow.shape} and {valid.shape}", path)
    valid = valid & np.isfinite(flow).all(2)
    encoded = np.zeros(flow.shape[:2] + (3,), np.uint16)
    # Clip rather than wrap, as for depth: a large motion must not come back as one of the other sign.
    encoded[..., :2] = np.clip(np.round(np.nan_to_num(flow) * FLOW_SCALE + FLOW_OFFSET), 0, 65535)
    encoded[..., 2] = valid
    encoded[~valid, :2] = FLOW_OFFSET
    _write_png(path, encoded[..., ::-1])  # cv2 writes BGR


def read_flow(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Read a KITTI flow PNG: (H x W x 2 float32 px, H x W bool validity); invalid pixels hold 0."""
    image = read_png(path)
    if image.dtype != np.uint16 or image.ndim != 3 or image.shape[2] != 3:
        raise EventDCError(f"flow PNG must be 16-bit with 3 channels (KITTI), got {image.dtype} {image.shape}", path)
    rgb = image[..., ::-1]
    valid = rgb[..., 2] > 0
    flow = (rgb[..., :2].astype(np.float32) - FLOW_OFFSET) / FLOW_SCALE
    flow[~valid] = 0.0
    return flow, valid


def write_mask(path: str | os.PathLike, mask: np.ndarray) -> None:
    """Write a uint8 label image (motion mask or instance ids)."""
    mask = np.asarray(mask)
    if mask.ndim != 2:
        raise EventDCError(f"mask must be H x W, got shape {mask.shape}", path)
    if mask.dtype == bool:
        mask = mask.astype(np.uint8) * 255
    if mask.dtype not in (np.uint8, np.uint16):
        raise EventDCError(f"mask must be bool, uint8 or uint16, got {mask.dtype}", path)
    _write_png(path, mask)


def read_mask(path: str | os.PathLike) -> np.ndarray:
    image = read_png(path)
    if image.ndim != 2:
        raise EventDCError(f"mask PNG must have one channel, got shape {image.shape}", path)
    return image
