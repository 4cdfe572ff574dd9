"""``eventdc build semisyn``: the paper's EventDC-SemiSyn from KITTI raw + KITTI depth completion.

Per DC frame (the paper's SemiSyn recipe, docs/datasets.md): the RGB gets a radial (zoom) motion blur, applied in linear
light about the image centre; the sparse input and GT are KITTI DC's ``velodyne_raw`` and
``groundtruth``; events come from the raw frames around it: the previous, current and next frame
(grey, linear) are interpolated with DIS optical flow until no pixel moves more than ``max_px``
(:func:`eventdc.events.interpolate_frames`) and the samples inside the event window (default
+-15 ms) drive the event simulator (:class:`eventdc.events.EventSimulator`). Everything is cropped
to 1216x256 at the bottom centre (KITTI's LiDAR does not cover the top rows).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from tqdm import tqdm

from eventdc.checks import add_window_argument, nonneg_float, nonneg_int, positive_float, positive_int
from eventdc.datasets.builders.common import (EventWindowStore, check_resume, finish_dataset, frame_keys,
                                              luminance, linear_to_srgb, sequence_done, srgb_to_linear)
from eventdc.datasets.external import centered_crop_box, sample_seed
from eventdc.datasets.builders.rosbag import elevation_beams
from eventdc.datasets.kitti import CAMERAS, KittiRawDrive, kitti_dc_frames, read_velodyne_bin
from eventdc.datasets.layout import DatasetWriter, make_meta
from eventdc.errors import EventDCError
from eventdc.events.interpolate import interpolate_frames
from eventdc.events.simulator import EventSimulator, simulator_config
from eventdc.events.stream import EventStream, concatenate
from eventdc.geometry import project_points, transform_points
from eventdc.io import read_depth, read_rgb
from eventdc.synth.blur import radial_blur

DEFAULT_CROP = (256, 1216)  # height, width (the paper's 1216x256)
VELODYNE_BEAMS = 64  # HDL-64E


def parse_sparse_mode(mode: str) -> int:
    """``dc`` -> 0 (DC's velodyne_raw); ``velodyne:K`` -> K (every K-th beam of the raw scan)."""
    if mode == "dc":
        return 0
    kind, _, arg = mode.partition(":")
    if kind == "velodyne" and arg.isdigit() and int(arg) >= 1:
        return int(arg)
    raise EventDCError(f"sparse must be 'dc' or 'velodyne:K' (every K-th of the 64 beams), got {mode!r}")


def velodyne_sparse(scan: np.ndarray, T_cam_velo: np.ndarray, K: np.ndarray, height: int, width: int,
                    beam_step: int, occlusion_window: int = 0) -> np.ndarray:
    """A raw KITTI scan projected into the (cropped) camera, keeping every ``beam_step``-th beam.

    KITTI scans carry no ring index: beams come from equal elevation bins (the HDL-64E's beams
    are not evenly spaced, so a bin is a close but not exact stand-in for a beam).
    """
    xyz = scan[:, :3].astype(np.float64)
    if beam_step > 1 and len(xyz):
        xyz = xyz[elevation_beams(xyz, VELODYNE_BEAMS) % beam_step == 0]
    return project_points(transform_points(xyz, T_cam_velo), K, height, width, occlusion_window=occlusion_window)


def window_events(frames: np.ndarray, stamps_us: np.ndarray, t0_us: int, t1_us: int, max_px: float = 1.0,
                  preset: str = "clean", seed: int = 0, max_steps: int = 64) -> EventStream:
    """Events in [t0, t1) simulated from a few video frames (T x H x W linear [0, 1]) around the window.

    The frames are interpolated to sub-pixel motion first; the simulator starts at the last
    (interpolated) sample at or before ``t0`` and runs to the first at or after ``t1``, and the
    events (time-interpolated between samples, as in ESIM) are cut to the window.
    """
    frames = np.asarray(frames, np.float32)
    stamps_us = np.asarray(stamps_us, np.int64)
    if len(frames) < 2 or stamps_us[0] > t0_us or stamps_us[-1] < t1_us:
        raise EventDCError(f"frames cover [{int(stamps_us[0]) if len(stamps_us) else None}, "
                           f"{int(stamps_us[-1]) if len(stamps_us) else None}] us, the window "
                           f"[{t0_us}, {t1_us}) us needs frames on both sides")
    h, w = frames.shape[1:]
    sim = EventSimulator(h, w, simulator_config(preset), seed=seed)
    chunks = []
    previous = None
    for frame, t in interpolate_frames(frames, stamps_us, max_px=max_px, max_steps=max_steps):
        if t <= t0_us:
            previous = (frame, t)
            continue
        if sim.time_us is None:
            sim.reset(np.clip(previous[0], 0.0, 1.0), previous[1])
        chunks.append(sim.step(np.clip(frame, 0.0, 1.0), t))
        if t >= t1_us:
            break
    events = concatenate(chunks) if chunks else EventStream.empty(w, h)
    return events.slice_time(t0_us, t1_us)


def _grey(path: Path, box: tuple[int, int, int, int]) -> np.ndarray:
    x0, y0, w, h = box
    return luminance(srgb_to_linear(read_rgb(path)[y0:y0 + h, x0:x0 + w]))


def build_semisyn(kitti_raw: str | os.PathLike, kitti_dc: str | os.PathLike, out: str | os.PathLike,
                  split: str = "train", blur_strength: float = 0.04, blur_steps: int = 8,
                  crop: tuple[int, int] = DEFAULT_CROP, window_us: tuple[int, int] = (-15000, 15000),
                  max_px: float = 1.0, simulator: str = "clean", seed: int = 0, cameras=("image_02",),
                  drives: list[str] | None = None, every: int = 1, max_samples: int | None = None,
                  sparse: str = "dc") -> dict:
    """Build SemiSyn from the DC ``split`` (train or val) into ``out``; resumes after a kill.

    ``sparse``: ``dc`` takes DC's velodyne_raw; ``velodyne:K`` projects the raw scan and keeps
    every K-th beam (e.g. ``velodyne:4`` for a 16-beam LiDAR).
    """
    beam_step = parse_sparse_mode(sparse)
    lo, hi = (int(v) for v in window_us)
    if hi <= lo:
        raise EventDCError(f"event window must end after it starts, got {window_us}")
    radial_blur(np.zeros((2, 2), np.float32), blur_strength, blur_steps)  # fail early on bad blur settings
    simulator_config(simulator)
    if any(c not in CAMERAS for c in cameras):
        raise EventDCError(f"cameras must be among {CAMERAS}, got {list(cameras)}")
    items = kitti_dc_frames(kitti_dc, split, tuple(cameras))
    if drives:
        items = [it for it in items if it[0] in set(drives)]
    items = [it for n, it in enumerate(items) if n % max(1, every) == 0][:max_samples]
    if not items:
        raise EventDCError(f"no KITTI DC frames selected in split {split!r}", kitti_dc)
    ch, cw = crop
    params = {"builder": "semisyn", "kitti_raw": str(Path(kitti_raw).resolve()),
              "kitti_dc": str(Path(kitti_dc).resolve()), "split": split, "blur_strength": float(blur_strength),
              "blur_steps": int(blur_steps), "crop": [int(ch), int(cw)], "window_us": [lo, hi],
              "max_px": float(max_px), "simulator": simulator, "seed": int(seed), "every": int(every),
              "max_samples": max_samples, "sparse": sparse}
    by_sequence: dict[str, list] = {}
    for drive, cam, frame in items:
        by_sequence.setdefault(f"{drive}_{cam[-2:]}", []).append((drive, cam, frame))
    meta = make_meta("semisyn", cw, ch, (lo, hi), sensors={"camera": "KITTI (Flea2), radial blur",
                     "lidar": "Velodyne HDL-64E, " + (f"raw scan, every {beam_step}-th beam" if beam_step
                                                      else "KITTI DC velodyne_raw"),
                     "events": f"simulated ({simulator})"},
                     generator={name: params for name in by_sequence})
    dc_root = Path(kitti_dc) / split
    written = 0
    bar = tqdm(total=len(items), desc="semisyn", unit=" samples")
    for name, frames in by_sequence.items():
        drive = KittiRawDrive(kitti_raw, frames[0][0])
        cam = frames[0][1]
        K, T_cam_velo = drive.camera(cam)
        first = read_rgb(drive.image_path(cam, frames[0][2]))
        H, W = first.shape[:2]
        x0, y0 = centered_crop_box(W, H, cw, ch, "bottom")
        Kc = K.copy()
        Kc[0, 2] -= x0
        Kc[1, 2] -= y0
        writer = DatasetWriter(out, meta).sequence(name, Kc, {"T_cam_velo": T_cam_velo})
        check_resume(writer.dir, params)
        if sequence_done(writer):
            bar.update(len(frames))
            finish_dataset(out, meta, name, "train" if split == "train" else "test",
                           frame_keys(name, [f for _, _, f in frames]))
            continue
        store = EventWindowStore(writer.dir)
        for _, _, frame in frames:
            if writer.has_sample(frame):
                bar.update(1)
                continue
            t = drive.timestamp(cam, frame)
            if not store.has(frame):
                neighbours = [f for f in (frame - 1, frame, frame + 1) if drive.image_path(cam, f).is_file()]
                stamps = np.array([drive.timestamp(cam, f) for f in neighbours], np.int64)
                grey = np.stack([_grey(drive.image_path(cam, f), (x0, y0, cw, ch)) for f in neighbours])
                try:
                    events = window_events(grey, stamps, t + lo, t + hi, max_px, simulator,
                                           seed=int(np.random.default_rng(sample_seed(seed, name, frame)).integers(1 << 31)))
                except EventDCError as exc:
                    raise EventDCError(f"frame {frame}: {exc.reason} (raw frames {neighbours} found)",
                                       drive.dir / cam / "data") from None
                store.save(frame, t + lo, t + hi, events)
            rgb = read_rgb(drive.image_path(cam, frame))
            blurred = linear_to_srgb(radial_blur(srgb_to_linear(rgb), blur_strength, blur_steps))
            png = f"{frame:010d}.png"
            gt = read_depth(dc_root / frames[0][0] / "proj_depth" / "groundtruth" / cam / png)
            sl = (slice(y0, y0 + ch), slice(x0, x0 + cw))
            if beam_step:
                sparse_m = velodyne_sparse(read_velodyne_bin(drive.velodyne_path(frame)), T_cam_velo, Kc, ch, cw,
                                           beam_step)
            else:
                sparse_m = read_depth(dc_root / frames[0][0] / "proj_depth" / "velodyne_raw" / cam / png)
            for label, img in (("velodyne_raw", sparse_m), ("groundtruth", gt)):
                if img.shape != (H, W) and not (label == "velodyne_raw" and beam_step):
                    raise EventDCError(f"{label} is {img.shape[1]}x{img.shape[0]}, the image {W}x{H}",
                                       dc_root / frames[0][0] / "proj_depth" / label / cam / png)
            if not beam_step:
                sparse_m = sparse_m[sl]
            writer.add_sample(frame, np.ascontiguousarray(blurred[sl]), sparse_m, gt[sl], t)
            written += 1
            bar.update(1)
        store.finish(writer, cw, ch)
        finish_dataset(out, meta, name, "train" if split == "train" else "test",
                       frame_keys(name, [f for _, _, f in frames]))
    bar.close()
    return {"samples": len(items), "written": written, "sequences": len(by_sequence)}


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("semisyn", help="EventDC-SemiSyn from KITTI raw + KITTI depth completion",
                              description="EventDC-SemiSyn: KITTI raw + KITTI depth completion with zoom blur "
                                          "and simulated events -> an eventdc-layout dataset.")
    p.add_argument("--kitti-raw", required=True, help="KITTI raw root (DATE/DATE_drive_NNNN_sync/...)")
    p.add_argument("--kitti-dc", required=True, help="KITTI depth-completion root ({train,val}/DRIVE/proj_depth)")
    p.add_argument("--out", required=True, help="output dataset folder (created; a rerun resumes it)")
    p.add_argument("--split", default="train", choices=("train", "val"),
                   help="DC split to convert (val goes to the dataset's test split)")
    p.add_argument("--blur-strength", type=nonneg_float, default=0.04,
                   help="largest zoom factor - 1, unitless (0 = no blur; default 0.04)")
    p.add_argument("--blur-steps", type=positive_int, default=8, help="number of scaled copies averaged (default 8)")
    p.add_argument("--crop", type=positive_int, nargs=2, default=list(DEFAULT_CROP[::-1]), metavar=("W", "H"),
                   help=f"centred crop in pixels (default {DEFAULT_CROP[1]} {DEFAULT_CROP[0]})")
    add_window_argument(p)
    p.add_argument("--max-px", type=positive_float, default=1.0,
                   help="largest motion between simulator samples in pixels (default 1)")
    p.add_argument("--simulator", default="clean", help="simulator preset: ideal, clean, noisy (default clean)")
    p.add_argument("--sparse", default="dc", help="dc (DC's velodyne_raw) or velodyne:K (raw scan, every K-th beam)")
    p.add_argument("--cameras", nargs="+", default=["image_02"], help="KITTI cameras (default image_02)")
    p.add_argument("--drives", nargs="+", help="only these drives")
    p.add_argument("--every", type=positive_int, default=1, help="keep every n-th frame (default 1)")
    p.add_argument("--max-samples", type=positive_int, help="at most this many samples (default: all)")
    p.add_argument("--seed", type=nonneg_int, default=0, help="seed of the event simulator's noise (default 0)")
    p.set_defaults(func=_cmd)


def _cmd(args) -> int:
    from eventdc.io import check_output

    check_output(args.out, "--out", folder=True, datasets={"--kitti-raw": args.kitti_raw, "--kitti-dc": args.kitti_dc},
                 protect=False)
    stats = build_semisyn(args.kitti_raw, args.kitti_dc, args.out, args.split, args.blur_strength, args.blur_steps,
                          (args.crop[1], args.crop[0]), tuple(args.window_us), args.max_px, args.simulator,
                          args.seed, tuple(args.cameras), args.drives, args.every, args.max_samples, args.sparse)
    print(f"{stats['samples']} samples in {stats['sequences']} sequences ({stats['written']} written now) "
          f"in {args.out}")
    return 0
