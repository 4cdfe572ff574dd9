"""One sequence of the data engine: scene, sensors, and the samples they record.

A sample is a pure function of (config, seed, sequence, frame): the scene comes from (seed,
sequence), the sensor noise from (seed, sequence, frame). Samples can therefore be made in any
order, by any number of processes, and still give the same bytes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from eventdc.events.stream import EventStream
from eventdc.geometry import project_points, project_to_pixels
from eventdc.synth.blur import radial_blur
from eventdc.synth.config import SynthConfig, event_window_offsets, zoom_blur_range
from eventdc.synth.scene import Scene, make_scene
from eventdc.synth.sensors import (Camera, EventCamera, Lidar, exposure_us, hat_weights, intrinsics, render_times,
                                   rgb_sensor)

START_US = 200_000  # first image instant: leaves room for the exposure, event window and LiDAR latency


def frame_time_us(cfg: SynthConfig, frame: int) -> int:
    return int(round(START_US + frame * 1e6 / cfg.frame_rate_hz))


@dataclass
class Sample:
    rgb: np.ndarray  # H x W x 3 uint8
    sparse: np.ndarray  # H x W float32 m, 0 = none
    gt: np.ndarray  # H x W float32 m, 0 = sky / beyond gt_max_depth_m
    motion: np.ndarray  # H x W uint8, 255 on moving bodies
    instance: np.ndarray  # H x W uint16
    events: EventStream
    timestamp_us: int
    stats: dict = field(default_factory=dict)
    lidar_motion: np.ndarray | None = None  # H x W x 2 px: each sparse point's image motion to the image instant


def _rng(seed: int, sequence: int, frame: int, stream: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(sequence), int(frame), stream]))


def zoom_blur_strength(cfg: SynthConfig, scene: Scene, seed: int, sequence: int, frame: int) -> float:
    """The sample's zoom blur: U(radial_blur_min, radial_blur_strength) x min(1, ego speed / ref speed),
    a pure function of (config, scene, seed, sequence, frame); 0 for an ego at rest."""
    lo, hi = zoom_blur_range(cfg)
    if hi <= 0:
        return 0.0
    u = float(_rng(seed, sequence, frame, 4).uniform(lo, hi))
    ref = cfg.radial_blur_ref_speed_mps
    return u * (min(1.0, abs(float(scene.ego_motion[4])) / ref) if ref > 0 else 1.0)


class SequenceEngine:
    """Sensors on one scene; ``sample(frame)`` renders the frame's RGB, events, LiDAR and ground truth."""

    def __init__(self, cfg: SynthConfig, seed: int, sequence: int, frames: int, scene: Scene | None = None):
        self.cfg, self.seed, self.sequence = cfg, int(seed), int(sequence)
        duration_s = frame_time_us(cfg, frames) * 1e-6 + 0.2
        self.scene = scene if scene is not None else make_scene(cfg, seed, sequence, duration_s)
        self.K = intrinsics(cfg.width, cfg.height, cfg.hfov_deg)
        self.camera = Camera(self.scene, self.K, cfg.width, cfg.height)
        own_view = cfg.event_baseline_m != 0 or (cfg.event_hfov_deg and cfg.event_hfov_deg != cfg.hfov_deg)
        self.K_events = intrinsics(cfg.width, cfg.height, cfg.event_hfov_deg or cfg.hfov_deg)
        self.event_view = Camera(self.scene, self.K_events, cfg.width, cfg.height, cfg.event_baseline_m) if own_view else None
        self.lidar = Lidar(self.scene, self.camera, cfg)

    @property
    def extrinsics(self) -> dict[str, np.ndarray]:
        out = {"camera_from_lidar": self.lidar.T_cl}
        if self.event_view is not None:
            T = np.eye(4)
            T[0, 3] = -self.cfg.event_baseline_m  # the event camera sits to the right
            out["events_from_camera"] = T
        return out

    @property
    def lidar_sweep(self) -> dict[str, float]:
        """The sweep timing calib.yaml records (layout.SWEEP_KEYS), from which a reader derives each
        point's instant (geometry.sweep_times)."""
        return {"rate_hz": self.cfg.lidar_rate_hz, "latency_us": self.cfg.lidar_latency_us}

    def sample(self, frame: int) -> Sample:
        cfg, sc = self.cfg, self.scene
        t = frame_time_us(cfg, frame)
        gt_view = self.camera.render(t * 1e-6)
        linear, events, info = self._expose(t, frame, gt_view)
        zoom = zoom_blur_strength(cfg, sc, self.seed, self.sequence, frame)
        if zoom > 0:
            linear = radial_blur(linear, zoom, cfg.radial_blur_steps)
        rgb = rgb_sensor(linear, sc.lighting, exposure_us(cfg, sc.lighting), cfg, _rng(self.seed, self.sequence, frame, 1))

        depth = gt_view.depth
        gt = np.where(np.isfinite(depth) & (depth <= cfg.gt_max_depth_m), depth, 0.0).astype(np.float32)
        body = sc.body_of(gt_view.prim)
        moving = (body >= 0) & sc.moving[np.maximum(body, 0)]
        instance = np.where(body >= 0, sc.instance_of_body[np.maximum(body, 0)], 0).astype(np.uint16)

        scan = self.lidar.scan(t, _rng(self.seed, self.sequence, frame, 2))
        sparse = self.lidar.sparse(scan)
        hit_body = sc.body_of(scan.prim)
        hit_moving = (hit_body >= 0) & sc.moving[np.maximum(hit_body, 0)]
        hit_instance = np.where(hit_body >= 0, sc.instance_of_body[np.maximum(hit_body, 0)], 0)
        stats = {"events": len(events), "sparse_density": float(np.count_nonzero(sparse)) / sparse.size,
                 "dynamic_fraction": float(moving.mean()), **info, "lighting": sc.lighting, "ego_mode": sc.ego_mode,
                 "ego_speed_mps": float(sc.ego_motion[4]), "radial_blur_strength": zoom,
                 **lidar_misalignment(scan, gt, self.K), **lidar_off_object(scan, instance, hit_instance, hit_moving, self.K),
                 **event_coverage(events, moving, gt)}
        return Sample(rgb, sparse, gt, (moving * 255).astype(np.uint8), instance, events, t, stats,
                      lidar_motion(scan, self.K, sparse.shape, self.cfg.lidar_occlusion_window))

    def compile_kernels(self) -> None:
        """Run the LiDAR scan and the event simulator once on frame 0 (the simulator on a flat grey
        radiance), so that their numba kernels are compiled and cached on disk; the camera's renders are
        left to whoever renders next. A second process calls this to compile beside a first render
        (``eventdc demo``: 47 s to the first sample on a 2-core AMD EPYC, 23 s with it)."""
        t = frame_time_us(self.cfg, 0)
        scan = self.lidar.scan(t, _rng(self.seed, self.sequence, 0, 2))
        lidar_motion(scan, self.K, self.lidar.sparse(scan).shape, self.cfg.lidar_occlusion_window)
        ev_cam = EventCamera(self.event_view or self.camera, self.cfg, self.scene.lighting, seed=0)
        grey = np.full((self.cfg.height, self.cfg.width, 3), 0.5, np.float32)
        ev_cam.feed(grey, t)
        ev_cam.feed(grey * 1.5, t + 1000)

    def _expose(self, t: int, frame: int, gt_view) -> tuple[np.ndarray, EventStream, dict]:
        """Linear RGB integrated over the exposure and the events of the window, from one series of
        renders no more than ``render_max_px`` apart."""
        cfg, sc = self.cfg, self.scene
        exposure = exposure_us(cfg, sc.lighting)
        w_lo, w_hi = event_window_offsets(cfg)
        lo, hi = t + w_lo, t + w_hi
        start, end = min(t - exposure / 2, lo), max(t + exposure / 2, hi)
        half_span = max(t - start, end - t)
        speed = self.camera.image_speed(t * 1e-6, half_span * 1e-6, gt_view)
        if self.event_view is not None:
            speed = max(speed, self.event_view.image_speed(t * 1e-6, half_span * 1e-6, self.event_view.render(t * 1e-6)))
        speed *= 1.2  # margin for points that enter the view during the window
        times, capped = render_times(start, end, speed, cfg)
        weights = hat_weights(times.astype(np.float64), t - exposure / 2, t + exposure / 2)
        ev_cam = EventCamera(self.event_view or self.camera, cfg, sc.lighting, seed=self._event_seed(frame))
        first = max(0, int(np.searchsorted(times, lo, side="right")) - 1)
        last = min(len(times) - 1, int(np.searchsorted(times, hi, side="left")))
        linear = np.zeros((cfg.height, cfg.width, 3), np.float64)
        for k, tk in enumerate(times):
            in_events = first <= k <= last
            if (weights[k] <= 0 or not cfg.motion_blur) and not in_events:
                continue
            view = self.camera.render(tk * 1e-6)
            if weights[k] > 0 and cfg.motion_blur:
                linear += weights[k] * view.radiance
            if in_events:
                ev_cam.feed(view.radiance if self.event_view is None else self.event_view.render(tk * 1e-6).radiance, tk)
        if not cfg.motion_blur:
            linear = gt_view.radiance.astype(np.float64)
        info = {"renders": int(len(times)), "capped": bool(capped), "speed_px_s": float(speed)}
        return linear.astype(np.float32), ev_cam.events(lo, hi), info

    def _event_seed(self, frame: int) -> int:
        return int(_rng(self.seed, self.sequence, frame, 3).integers(1 << 62))


def lidar_misalignment(scan, gt: np.ndarray, K: np.ndarray, px: float = 1.0, metres: float = 0.5) -> dict:
    """Share of in-image LiDAR returns that are off: their surface point lies more than ``px`` pixels
    away at the image instant, or their depth is more than ``metres`` outside the GT depths of the
    3x3 pixels around where they land (the window absorbs pixel rounding on slanted surfaces; GT 0,
    the sky, counts as off)."""
    H, W = gt.shape
    u, v, z = project_to_pixels(scan.points_cam, K)
    ut, vt, _ = project_to_pixels(scan.true_cam, K)
    ui, vi = np.floor(u + 0.5), np.floor(v + 0.5)
    inside = (z > 0) & (ui >= 0) & (ui < W) & (vi >= 0) & (vi < H)
    if not inside.any():
        return {"lidar_points": 0, "lidar_off_fraction": math.nan, "lidar_shift_fraction": math.nan,
                "lidar_depth_off_fraction": math.nan}
    kernel = np.ones((3, 3), np.uint8)
    lo = cv2.erode(np.where(gt > 0, gt, np.inf).astype(np.float32), kernel)
    hi = cv2.dilate(gt, kernel)
    shift = np.hypot(u - ut, v - vt)[inside] > px
    r, c = vi[inside].astype(int), ui[inside].astype(int)
    zz = z[inside]
    depth_off = (gt[r, c] <= 0) | (zz < lo[r, c] - metres) | (zz > hi[r, c] + metres)
    return {"lidar_points": int(inside.sum()), "lidar_off_fraction": float((shift | depth_off).mean()),
            "lidar_shift_fraction": float(shift.mean()), "lidar_depth_off_fraction": float(depth_off.mean())}


def lidar_motion(scan, K: np.ndarray, shape: tuple[int, int], occlusion_window: int = 0) -> np.ndarray:
    """Per pixel of the sparse map, the image motion (px, H x W x 2) of the return that lands there, from
    where it lands to where its surface point is at the image instant; 0 where no return lands. The
    z-buffer and occlusion window are the sparse map's, so each pixel holds its own point's motion."""
    H, W = shape
    u, v, _ = project_to_pixels(scan.points_cam, K)
    ut, vt, _ = project_to_pixels(scan.true_cam, K)
    return np.stack([project_points(scan.points_cam, K, H, W, values=ut - u, occlusion_window=occlusion_window),
                     project_points(scan.points_cam, K, H, W, values=vt - v, occlusion_window=occlusion_window)], -1)


def _landing_pixels(scan, K: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row and column where each return lands in the image, and which returns land inside it."""
    H, W = shape
    u, v, z = project_to_pixels(scan.points_cam, K)
    ui, vi = np.floor(u + 0.5), np.floor(v + 0.5)
    inside = (z > 0) & (ui >= 0) & (ui < W) & (vi >= 0) & (vi < H)
    return np.where(inside, vi, 0).astype(int), np.where(inside, ui, 0).astype(int), inside


def lidar_off_object(scan, instance: np.ndarray, hit_instance: np.ndarray, hit_moving: np.ndarray,
                     K: np.ndarray) -> dict:
    """Counts of in-image returns from moving bodies and from the rest, and of those that land on a
    pixel showing another instance than the one they hit, at the image instant (the sparse value a
    network reads there belongs to something else). The ground, the sky and the kerbs share instance 0."""
    r, c, inside = _landing_pixels(scan, K, instance.shape)
    off = inside & (instance[r, c] != hit_instance)
    return {"lidar_moving_points": int((inside & hit_moving).sum()), "lidar_moving_off": int((off & hit_moving).sum()),
            "lidar_static_points": int((inside & ~hit_moving).sum()), "lidar_static_off": int((off & ~hit_moving).sum())}


def event_coverage(events: EventStream, moving: np.ndarray, gt: np.ndarray) -> dict:
    """Pixel counts of the moving-object mask and of the static scene (valid GT, not moving: no sky),
    of those pixels that fired at least one event in the window, and of their events."""
    counts = np.bincount(events.y.astype(np.int64) * moving.shape[1] + events.x.astype(np.int64),
                         minlength=moving.size).reshape(moving.shape)
    static = (gt > 0) & ~moving
    return {"moving_px": int(moving.sum()), "moving_px_fired": int(((counts > 0) & moving).sum()),
            "moving_events": int(counts[moving].sum()), "static_px": int(static.sum()),
            "static_px_fired": int(((counts > 0) & static).sum()), "static_events": int(counts[static].sum())}
