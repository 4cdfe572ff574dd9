"""Sensors on top of the caster: pinhole renders, the RGB camera, the event camera and the LiDAR."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from eventdc.events.simulator import EventSimulator, simulator_config
from eventdc.events.stream import EventStream, concatenate
from eventdc.geometry import invert_pose, make_pose, project_points, project_to_pixels, transform_points
from eventdc.synth import render as R
from eventdc.synth.config import SynthConfig
from eventdc.synth.lidars import LIDAR_COLUMNS, LIDAR_MODELS
from eventdc.synth.scene import Scene


# The 12 edges of a box whose 8 corners are ordered as in Camera._corners (x slowest, z fastest).
_EDGES = np.array([(i, j) for i in range(8) for j in range(i + 1, 8) if bin(i ^ j).count("1") == 1])


def intrinsics(width: int, height: int, hfov_deg: float) -> np.ndarray:
    """Square-pixel pinhole K with the principal point at the image centre."""
    f = (width / 2) / math.tan(math.radians(hfov_deg) / 2)
    return np.array([[f, 0.0, (width - 1) / 2], [0.0, f, (height - 1) / 2], [0.0, 0.0, 1.0]])


# Per lighting: sun elevation (deg), sun rgb, ambient rgb, sky zenith rgb, sky horizon rgb, headlight
# gain, emission gain, default exposure (us), camera gain.
LIGHTING = {
    "day": (50.0, (2.2, 2.1, 1.9), (0.45, 0.5, 0.6), (0.45, 0.7, 1.3), (1.1, 1.2, 1.3), 0.0, 0.0, 8000, 0.55),
    "dusk": (6.0, (1.1, 0.6, 0.3), (0.16, 0.15, 0.2), (0.12, 0.16, 0.35), (0.9, 0.5, 0.3), 0.3, 0.35, 16000, 1.0),
    "night": (35.0, (0.015, 0.015, 0.02), (0.012, 0.013, 0.018), (0.004, 0.005, 0.012), (0.03, 0.025, 0.025),
              1.5, 1.0, 25000, 2.5),
}


def light_vector(lighting: str, sun_azimuth: float, pixel_angle: float) -> np.ndarray:
    elev, sun, amb, zen, hor, head, emit, _, _ = LIGHTING[lighting]
    e = math.radians(elev)
    sun_dir = (math.cos(e) * math.cos(sun_azimuth), math.cos(e) * math.sin(sun_azimuth), math.sin(e))
    return np.array([*sun_dir, *sun, *amb, *zen, *hor, head, emit, pixel_angle], np.float64)


def exposure_us(cfg: SynthConfig, lighting: str) -> int:
    return int(cfg.exposure_us or LIGHTING[lighting][7])


@dataclass
class View:
    """One pinhole render: linear radiance, z-depth (inf = sky), primitive id (-1 ground, -2 sky)."""

    radiance: np.ndarray
    depth: np.ndarray
    prim: np.ndarray


class Camera:
    """A pinhole camera rigidly mounted on the ego, ``right_m`` to the right of the RGB camera."""

    def __init__(self, scene: Scene, K: np.ndarray, width: int, height: int, right_m: float = 0.0):
        self.scene, self.K, self.width, self.height, self.right_m = scene, K, width, height, right_m
        self.Kinv = np.linalg.inv(K)
        self.light = light_vector(scene.lighting, scene.sun_azimuth, 1.0 / K[0, 0])
        half = scene.prim_half
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], np.float64)
        self._corners = scene.prim_off[:, None, :] + half[:, None, :] * signs[None]  # body frame (N, 8, 3)

    def pose(self, t_s: float) -> np.ndarray:
        return self.scene.camera_pose(np.array([t_s]), self.right_m)[0]

    def _bboxes(self, T_wc: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """Pixel boxes (u0, u1, v0, v1) of every primitive's bounding box; empty when behind."""
        p = poses[0, self.scene.prim_obj]  # (N, 5)
        c, s = p[:, 3:4], p[:, 4:5]
        bx, by, bz = self._corners[..., 0], self._corners[..., 1], self._corners[..., 2]
        world = np.stack([p[:, 0:1] + c * bx - s * by, p[:, 1:2] + s * bx + c * by, p[:, 2:3] + bz], axis=-1)
        R_cw, o = T_wc[:3, :3].T, T_wc[:3, 3]
        cam = (world - o) @ R_cw.T
        near = 1e-2
        # Clip against the near plane: the visible part's corners are the corners in front plus the
        # points where the 12 edges cross the plane (else boxes beside the camera cover the image).
        a, b = cam[:, _EDGES[:, 0]], cam[:, _EDGES[:, 1]]
        za, zb = a[..., 2], b[..., 2]
        crosses = (za - near) * (zb - near) < 0
        with np.errstate(divide="ignore", invalid="ignore"):
            f = np.where(crosses, (near - za) / (zb - za), np.nan)
        cuts = a + f[..., None] * (b - a)  # NaN where the edge does not cross
        pts = np.concatenate([np.where((cam[..., 2] >= near)[..., None], cam, np.nan), cuts], axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.K[0, 0] * pts[..., 0] / pts[..., 2] + self.K[0, 2]
            v = self.K[1, 1] * pts[..., 1] / pts[..., 2] + self.K[1, 2]
        visible = np.isfinite(u).any(1)
        u, v = np.where(np.isfinite(u), u, np.nan), np.where(np.isfinite(v), v, np.nan)
        box = np.full((len(cam), 4), [1.0, 0.0, 1.0, 0.0])
        if visible.any():
            uv, vv = u[visible], v[visible]
            box[visible] = np.stack([np.floor(np.nanmin(uv, 1)) - 1, np.ceil(np.nanmax(uv, 1)) + 1,
                                     np.floor(np.nanmin(vv, 1)) - 1, np.ceil(np.nanmax(vv, 1)) + 1], 1)
        box[:, :2] = np.clip(box[:, :2], -1, self.width)
        box[:, 2:] = np.clip(box[:, 2:], -1, self.height)
        return box.astype(np.int64)

    def render(self, t_s: float, shade: bool = True) -> View:
        sc = self.scene
        T_wc = self.pose(t_s)
        poses = sc.poses(np.array([t_s]))
        depth = np.empty((self.height, self.width), np.float64)
        prim = np.empty((self.height, self.width), np.int64)
        origin = np.ascontiguousarray(T_wc[:3, 3])
        R_wc = np.ascontiguousarray(T_wc[:3, :3])
        R.cast_camera(origin, R_wc, self.Kinv, self.height, self.width, self._bboxes(T_wc, poses), sc.prim_type,
                      sc.prim_obj, sc.prim_off, sc.prim_size, poses, sc.road, depth, prim)
        radiance = np.zeros((self.height, self.width, 3), np.float32)
        if shade:
            R.shade_camera(origin, R_wc, self.Kinv, depth, prim, sc.prim_type, sc.prim_obj, sc.prim_off, sc.prim_size,
                           sc.prim_mat, sc.prim_colour, sc.prim_seed, poses, sc.road, self.light, sc.texture_contrast,
                           radiance)
        return View(radiance, depth.astype(np.float32), prim)

    def image_speed(self, t_s: float, half_window_s: float, view: View, step: int = 4) -> float:
        """Largest image motion (px/s) of the scene points seen at ``t_s``, over ``t_s +- half_window_s``."""
        sc = self.scene
        vs, us = np.mgrid[0:self.height:step, 0:self.width:step]
        us, vs = us.ravel(), vs.ravel()
        z = view.depth[vs, us].astype(np.float64)
        z = np.where(np.isfinite(z), z, 1e4)
        ray = np.c_[us, vs, np.ones_like(us)] @ self.Kinv.T
        cam = ray * z[:, None]
        world = transform_points(cam, self.pose(t_s))
        prim = view.prim[vs, us]
        body = sc.body_of(prim)
        prev = None
        speed = 0.0
        ticks = np.linspace(t_s - half_window_s, t_s + half_window_s, 9)
        for tau in ticks:
            pts = sc.carry(world, body, t_s, tau)
            u, v, zz = project_to_pixels(transform_points(pts, invert_pose(self.pose(tau))), self.K)
            uv = np.where((zz > 0.05)[:, None], np.c_[u, v], np.nan)
            if prev is not None:
                d = np.linalg.norm(uv - prev, axis=1)
                if np.isfinite(d).any():
                    speed = max(speed, float(np.nanmax(d)) / (ticks[1] - ticks[0]))
            prev = uv
        return speed


def hat_weights(times: np.ndarray, a: float, b: float) -> np.ndarray:
    """Weights w with sum_k w_k f(t_k) = mean over [a, b] of the piecewise-linear interpolant of f."""
    w = np.zeros(len(times))
    for k in range(len(times) - 1):
        t0, t1 = times[k], times[k + 1]
        lo, hi = max(a, t0), min(b, t1)
        if hi <= lo:
            continue
        dt = t1 - t0
        s0, s1 = (lo - t0) / dt, (hi - t0) / dt
        w[k] += dt * ((s1 - s1 * s1 / 2) - (s0 - s0 * s0 / 2))
        w[k + 1] += dt * (s1 * s1 - s0 * s0) / 2
    return w / (b - a)


def render_times(start_us: float, end_us: float, speed_px_s: float, cfg: SynthConfig) -> tuple[np.ndarray, bool]:
    """Integer-µs render instants over ``[start, end]`` with at most ``render_max_px`` of motion
    between neighbours (unless ``max_renders`` caps them: then the flag is True)."""
    span_s = (end_us - start_us) * 1e-6
    wanted = max(2, int(math.ceil(speed_px_s * span_s / cfg.render_max_px)))
    n = min(wanted, cfg.max_renders - 1)
    times = np.round(np.linspace(start_us, end_us, n + 1)).astype(np.int64)
    return np.unique(times), wanted > n


def luminance(rgb: np.ndarray) -> np.ndarray:
    return rgb[..., 0] * 0.2126 + rgb[..., 1] * 0.7152 + rgb[..., 2] * 0.0722


def rgb_sensor(linear: np.ndarray, lighting: str, exposure: int, cfg: SynthConfig, rng: np.random.Generator) -> np.ndarray:
    """Exposure, shot and read noise, camera gain, gamma, 8 bits."""
    scale = exposure / 8000.0
    full = cfg.full_well_e * 0.5  # radiance 2 (bright sun on white) fills the well at 8 ms
    electrons = np.clip(linear * scale, 0, 2.0) * full
    noisy = electrons + np.sqrt(electrons) * rng.standard_normal(electrons.shape) \
        + cfg.read_noise_e * rng.standard_normal(electrons.shape)
    signal = np.clip(noisy / full * LIGHTING[lighting][8], 0.0, 1.0)
    return np.round(signal ** (1.0 / cfg.gamma) * 255.0).astype(np.uint8)


def event_config(cfg: SynthConfig, lighting: str):
    """The configured simulator preset with the noise / mismatch overrides; at night more shot noise and
    threshold jitter (low light)."""
    overrides = {}
    if cfg.event_shot_noise_hz >= 0:
        overrides["shot_noise_hz"] = cfg.event_shot_noise_hz
    if cfg.event_threshold_sigma >= 0:
        overrides["sigma"] = cfg.event_threshold_sigma
    base = simulator_config(cfg.event_preset, **overrides)
    if lighting != "night":
        return base
    return replace(base, shot_noise_hz=base.shot_noise_hz + 2.0, jitter=max(base.jitter, 0.05)).validate()


class EventCamera:
    """Feeds log luminance of successive renders to the simulator; events clipped to the window."""

    def __init__(self, camera: Camera, cfg: SynthConfig, lighting: str, seed: int):
        self.camera = camera
        self.sim = EventSimulator(camera.height, camera.width, event_config(cfg, lighting), seed=seed, log_input=True)
        self.eps = self.sim.config.log_eps
        self.chunks: list[EventStream] = []

    def feed(self, radiance: np.ndarray, t_us: int) -> None:
        self.chunks.append(self.sim.step(np.log(luminance(radiance) + self.eps).astype(np.float32), int(t_us)))

    def events(self, t_start_us: int, t_end_us: int) -> EventStream:
        out = concatenate(self.chunks) if self.chunks else EventStream.empty(self.camera.width, self.camera.height)
        return out.slice_time(t_start_us, t_end_us + 1)


def calibration_error(rot_deg: float, trans_m: float) -> np.ndarray | None:
    """The error of a miscalibrated camera-from-lidar extrinsic, in the camera frame (OpenCV axes):
    a rotation by ``rot_deg`` about the vertical (y) axis, then a shift by ``trans_m`` along x. A point
    at the image centre moves f*tan(rot) px to the right, any point f*trans/z px more. None when both are 0."""
    if rot_deg == 0 and trans_m == 0:
        return None
    r = math.radians(rot_deg)
    rot = np.array([[math.cos(r), 0.0, math.sin(r)], [0.0, 1.0, 0.0], [-math.sin(r), 0.0, math.cos(r)]])
    return make_pose(rot, [trans_m, 0.0, 0.0])


@dataclass
class LidarScan:
    """The LiDAR returns in the camera frame (uncompensated or deskewed) with their provenance."""

    points_cam: np.ndarray  # (N, 3) as the pipeline projects them
    beam: np.ndarray  # (N,) beam index in the full table
    time_us: np.ndarray  # (N,) column instant
    true_cam: np.ndarray  # (N, 3) where the hit surface point is at the image instant
    prim: np.ndarray  # (N,) primitive (-1 ground)


class Lidar:
    """A rotating multi-beam LiDAR on the ego, casting only the columns that can reach the image."""

    def __init__(self, scene: Scene, camera: Camera, cfg: SynthConfig):
        self.scene, self.camera, self.cfg = scene, camera, cfg
        table = LIDAR_MODELS[cfg.lidar_model]
        beams = np.arange(len(table))
        if cfg.lidar_beams_keep:
            step = len(table) // cfg.lidar_beams_keep
            beams = beams[::step][:cfg.lidar_beams_keep]
        self.beams = beams
        self.elevations = np.deg2rad(table[beams])
        columns = cfg.lidar_columns or LIDAR_COLUMNS[cfg.lidar_model]
        half_fov = math.atan((camera.width / 2) / camera.K[0, 0]) + math.radians(3.0)
        k_max = int(math.ceil(half_fov / (2 * math.pi) * columns))
        self.azimuths = 2 * math.pi * np.arange(k_max, -k_max - 1, -1) / columns  # scan order: left to right
        self.T_bl = make_pose(np.eye(3), [cfg.lidar_forward_m, 0.0, scene.camera_height + cfg.lidar_height_m])
        T_bc = invert_pose(scene.camera_pose(np.array([0.0]))[0]) @ scene.ego_pose(np.array([0.0]))[0]
        self.calib_error = calibration_error(cfg.lidar_calib_rot_deg, cfg.lidar_calib_trans_m)
        # The camera-from-lidar extrinsic the pipeline uses (fixed; it goes to calib.yaml): the true one,
        # or with lidar_calib_* the miscalibrated one (then the sparse map is misregistered, GT is not).
        self.T_cl = T_bc @ self.T_bl if self.calib_error is None else self.calib_error @ T_bc @ self.T_bl

    def column_times_us(self, t_image_us: int) -> np.ndarray:
        """Column instants: the sweep passes azimuth 0 (the camera axis) at ``t_image - latency``."""
        t_forward = t_image_us - self.cfg.lidar_latency_us
        return t_forward - self.azimuths / (2 * math.pi * self.cfg.lidar_rate_hz) * 1e6

    def scan(self, t_image_us: int, rng: np.random.Generator) -> LidarScan:
        sc, cfg = self.scene, self.cfg
        t_cols = self.column_times_us(t_image_us)
        t_s = t_cols * 1e-6
        T_wl = sc.ego_pose(t_s) @ self.T_bl
        poses = sc.poses(t_s)
        nb, nc = len(self.elevations), len(self.azimuths)
        ranges = np.empty((nb, nc))
        prims = np.empty((nb, nc), np.int64)
        R.cast_lidar(np.ascontiguousarray(T_wl[:, :3, 3]), np.ascontiguousarray(T_wl[:, :3, :3]), self.elevations,
                     self.azimuths, sc.prim_type, sc.prim_obj, sc.prim_off, sc.prim_size, sc.prim_radius, poses,
                     sc.road, ranges, prims)
        ce, se = np.cos(self.elevations)[:, None], np.sin(self.elevations)[:, None]
        dir_l = np.stack([ce * np.cos(self.azimuths)[None], ce * np.sin(self.azimuths)[None],
                          np.broadcast_to(se, (nb, nc))], -1)
        b_idx, c_idx = np.nonzero(ranges <= cfg.lidar_max_range_m)
        r_true = ranges[b_idx, c_idx]
        d_l = dir_l[b_idx, c_idx]
        d_w = np.einsum("nij,nj->ni", T_wl[c_idx, :3, :3], d_l)
        info = np.empty((len(r_true), 2))
        R.lidar_surface(np.ascontiguousarray(T_wl[:, :3, 3]), np.ascontiguousarray(d_w), r_true, prims[b_idx, c_idx],
                        c_idx, sc.prim_type, sc.prim_obj, sc.prim_off, sc.prim_size, sc.prim_mat, sc.prim_colour,
                        sc.prim_seed, poses, sc.road, sc.texture_contrast, info)
        albedo, cos_inc = info[:, 0], info[:, 1]
        p_drop = cfg.lidar_dropout + 0.6 * np.clip((0.05 - albedo) / 0.05, 0, 1) + 0.5 * np.clip((0.1 - cos_inc) / 0.1, 0, 1)
        keep = rng.random(len(r_true)) >= np.clip(p_drop, 0, 1)
        noise = cfg.lidar_range_sigma_m * rng.standard_normal(len(r_true))
        b_idx, c_idx, r_true, d_l, d_w, noise = b_idx[keep], c_idx[keep], r_true[keep], d_l[keep], d_w[keep], noise[keep]
        prim = prims[b_idx, c_idx]
        p_l = d_l * (r_true + noise)[:, None]
        T_cw_img = invert_pose(self.camera.pose(t_image_us * 1e-6))
        if cfg.lidar_deskew:
            p_w = np.einsum("nij,nj->ni", T_wl[c_idx, :3, :3], p_l) + T_wl[c_idx, :3, 3]
            points_cam = transform_points(p_w, T_cw_img)
            if self.calib_error is not None:  # deskewing uses the same (wrong) extrinsic
                points_cam = transform_points(points_cam, self.calib_error)
        else:
            points_cam = transform_points(p_l, self.T_cl)
        # Where each hit surface point is at the image instant (ground truth of the misalignment).
        hit_w = T_wl[c_idx, :3, 3] + d_w * r_true[:, None]
        body = sc.body_of(prim)
        true_w = sc.carry(hit_w, body, t_s[c_idx], t_image_us * 1e-6)
        return LidarScan(points_cam, self.beams[b_idx], t_cols[c_idx], transform_points(true_w, T_cw_img), prim)

    def sparse(self, scan: LidarScan) -> np.ndarray:
        cam = self.camera
        return project_points(scan.points_cam, cam.K, cam.height, cam.width,
                              occlusion_window=self.cfg.lidar_occlusion_window)
