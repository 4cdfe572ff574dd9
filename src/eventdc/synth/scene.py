"""Procedural, seeded street scenes, continuous in time.

World frame: x forward along the road at s=0, y left, z up, metres. The road is a circular arc of
curvature ``kappa`` (a straight line for 0) with two lanes per direction (right-hand traffic) and
parking strips, kerbs, raised sidewalks, verges, facades, poles, trees, parked and moving vehicles,
pedestrians and cyclists. Every body moves on a closed-form arc (constant speed and yaw rate), so a
sensor can sample the scene at any instant. The ego follows an arc too, plus, in handheld mode, a
rotational shake and a step bob made of sinusoids.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from eventdc.geometry import make_pose, rotation_xyz
from eventdc.synth import render as R
from eventdc.synth.config import SynthConfig

LANE_WIDTH = 3.3
ROAD_HALF_WIDTH = 2 * LANE_WIDTH + 2.2  # two lanes and a parking strip each side
SIDEWALK_WIDTH = 3.5
KERB_HEIGHT = 0.15
# Camera axes (x right, y down, z forward) in the body frame (x forward, y left, z up).
R_BODY_CAM = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def arc_positions(motion: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    """Poses (x, y, z, yaw) of bodies on arcs ``motion[..., :] = (x0, y0, z0, yaw0, speed, yaw_rate)`` at
    times ``t_s`` (seconds); ``motion[..., 0]`` and ``t_s`` broadcast against each other."""
    t = np.asarray(t_s, dtype=np.float64)
    x0, y0, z0, yaw0, v, w = (motion[..., k] for k in range(6))
    yaw = yaw0 + w * t
    turning = np.abs(w) > 1e-9
    w_safe = np.where(turning, w, 1.0)
    x = np.where(turning, x0 + v / w_safe * (np.sin(yaw) - np.sin(yaw0)), x0 + v * t * np.cos(yaw0))
    y = np.where(turning, y0 - v / w_safe * (np.cos(yaw) - np.cos(yaw0)), y0 + v * t * np.sin(yaw0))
    return np.stack([x, y, np.broadcast_to(z0, x.shape), yaw], axis=-1)


def pose_matrices(p: np.ndarray) -> np.ndarray:
    """``(..., 4, 4)`` world-from-body transforms from (x, y, z, yaw) rows."""
    T = np.zeros(p.shape[:-1] + (4, 4))
    c, s = np.cos(p[..., 3]), np.sin(p[..., 3])
    T[..., 0, 0], T[..., 0, 1], T[..., 1, 0], T[..., 1, 1] = c, -s, s, c
    T[..., 2, 2] = T[..., 3, 3] = 1.0
    T[..., :3, 3] = p[..., :3]
    return T


def road_frame(kappa: float, s: np.ndarray, lateral: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World (x, y) and heading of the road point at arc length ``s`` and left offset ``lateral``."""
    s, lateral = np.asarray(s, dtype=np.float64), np.asarray(lateral, dtype=np.float64)
    if abs(kappa) < 1e-9:
        return s, lateral + 0 * s, 0 * s
    r = 1.0 / kappa
    theta = s * kappa
    return (r - lateral) * np.sin(theta), r - (r - lateral) * np.cos(theta), theta


def lane_yaw_rate(kappa: float, lateral: float, speed: float) -> float:
    """Yaw rate of a body driving at ``speed`` along the road at offset ``lateral`` (signed speed)."""
    return speed * kappa / (1.0 - kappa * lateral)


@dataclass
class Scene:
    """Flat arrays for the numba caster, plus the motions of the bodies and the ego."""

    kappa: float
    road: np.ndarray  # kappa, road half width, sidewalk width, lane width, kerb height, texture seed
    motion: np.ndarray  # (bodies, 6): x0, y0, z0, yaw0, speed, yaw_rate
    moving: np.ndarray  # (bodies,) bool
    prim_type: np.ndarray
    prim_obj: np.ndarray
    prim_off: np.ndarray
    prim_size: np.ndarray
    prim_mat: np.ndarray
    prim_colour: np.ndarray
    prim_seed: np.ndarray
    ego_motion: np.ndarray  # (6,) as one body
    ego_shake: np.ndarray  # (3 axes, 2 harmonics, 3: amplitude rad, frequency Hz, phase)
    ego_bob: np.ndarray  # amplitude m, frequency Hz
    camera_height: float
    lighting: str
    ego_mode: str
    sun_azimuth: float = 0.0
    labels: list[str] = field(default_factory=list)
    texture_contrast: float = 1.0  # scales the procedural textures (render._albedo); 0: flat materials

    @property
    def prim_half(self) -> np.ndarray:
        """``(N, 3)`` half extents of each primitive's bounding box in its body frame."""
        s, kind = self.prim_size, self.prim_type[:, None]
        return np.where(kind == R.BOX, s, np.where(kind == R.CYLINDER, s[:, [0, 0, 2]],
                                                   np.where(kind == R.WHEEL, s[:, [0, 1, 0]], s[:, [0, 0, 0]])))

    @property
    def prim_radius(self) -> np.ndarray:
        """Radius of each primitive's bounding sphere."""
        s, kind = self.prim_size, self.prim_type
        radius = np.where(kind == R.BOX, np.linalg.norm(s, axis=1),
                          np.where(kind == R.CYLINDER, np.hypot(s[:, 0], s[:, 2]),
                                   np.where(kind == R.WHEEL, np.hypot(s[:, 0], s[:, 1]), s[:, 0])))
        return radius.astype(np.float64)

    @property
    def instance_of_body(self) -> np.ndarray:
        """Instance id per body: index + 1; 0 for the ground, the sky and the kerbs (stuff, not things)."""
        ids = np.arange(1, len(self.motion) + 1, dtype=np.int64)
        ids[[label in ("kerb", "static") for label in self.labels]] = 0
        return ids

    def poses(self, t_s: np.ndarray) -> np.ndarray:
        """Body pose table ``(T, bodies, 6)`` = (x, y, z, cos yaw, sin yaw, odometer) for the caster; the
        odometer is the distance travelled since t = 0 (it turns wheels and swings legs)."""
        t = np.atleast_1d(t_s)[:, None]
        p = arc_positions(self.motion[None], t)
        odo = (self.motion[None, :, 4] * t)[..., None]
        return np.ascontiguousarray(np.concatenate([p[..., :3], np.cos(p[..., 3:]), np.sin(p[..., 3:]), odo], axis=-1))

    def body_poses(self, t_s: float, bodies: np.ndarray | None = None) -> np.ndarray:
        """World-from-body transforms at ``t_s``: all bodies ``(B, 4, 4)``, or ``bodies[i]`` at ``t_s[i]``."""
        if bodies is None:
            return pose_matrices(arc_positions(self.motion, t_s))
        return pose_matrices(arc_positions(self.motion[bodies], t_s))

    def body_of(self, prim: np.ndarray) -> np.ndarray:
        """Body index of primitive ids (-1 for the ground and the sky)."""
        return np.where(prim >= 0, self.prim_obj[np.maximum(prim, 0)], -1)

    def carry(self, points: np.ndarray, body: np.ndarray, t_from: np.ndarray, t_to: np.ndarray) -> np.ndarray:
        """World points attached to ``body`` (-1: the ground) at ``t_from``, moved rigidly to ``t_to``."""
        out = np.array(points, dtype=np.float64, copy=True)
        moving = (body >= 0) & self.moving[np.maximum(body, 0)]
        if moving.any():
            then = self.body_poses(np.broadcast_to(t_from, len(points))[moving], body[moving])
            now = self.body_poses(np.broadcast_to(t_to, len(points))[moving], body[moving])
            rel = now @ np.linalg.inv(then)
            out[moving] = np.einsum("nij,nj->ni", rel[:, :3, :3], out[moving]) + rel[:, :3, 3]
        return out

    def ego_pose(self, t_s: np.ndarray) -> np.ndarray:
        """``(T, 4, 4)`` world-from-body transforms of the ego (ground level, x forward)."""
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        p = arc_positions(self.ego_motion, t)
        angles = np.zeros((len(t), 3))
        for axis in range(3):
            for a, f, ph in self.ego_shake[axis]:
                angles[:, axis] += a * np.sin(2 * np.pi * f * t + ph)
        out = np.empty((len(t), 4, 4))
        for k in range(len(t)):
            Rw = rotation_xyz(angles[k, 0], angles[k, 1], p[k, 3] + angles[k, 2])
            bob = self.ego_bob[0] * np.sin(2 * np.pi * self.ego_bob[1] * t[k])
            out[k] = make_pose(Rw, [p[k, 0], p[k, 1], p[k, 2] + bob])
        return out

    def camera_pose(self, t_s: np.ndarray, right_m: float = 0.0) -> np.ndarray:
        """``(T, 4, 4)`` world-from-camera (OpenCV axes) of a camera ``right_m`` right of the RGB one."""
        T_bc = make_pose(R_BODY_CAM, [0.0, -right_m, self.camera_height])
        return self.ego_pose(t_s) @ T_bc


class SceneBuilder:
    """Collects bodies and primitives; ``build`` packs them into a :class:`Scene`."""

    def __init__(self):
        self.motion: list[list[float]] = []
        self.moving: list[bool] = []
        self.labels: list[str] = []
        self.prims: list[tuple] = []

    def body(self, label: str, x: float, y: float, yaw: float, speed: float = 0.0, yaw_rate: float = 0.0,
             z: float = 0.0) -> int:
        self.motion.append([x, y, z, yaw, speed, yaw_rate])
        self.moving.append(abs(speed) > 1e-6)
        self.labels.append(label)
        return len(self.motion) - 1

    def prim(self, body: int, kind: int, off, size, mat: int, colour, seed: int) -> None:
        self.prims.append((kind, body, tuple(off), tuple(size), mat, tuple(colour), seed))

    def build(self, road: np.ndarray, ego_motion, camera_height: float, lighting: str, ego_mode: str,
              sun_azimuth: float = 0.0, ego_shake: np.ndarray | None = None, ego_bob: np.ndarray | None = None,
              texture_contrast: float = 1.0) -> "Scene":
        kinds, objs, offs, sizes, mats, cols, seeds = zip(*self.prims)
        return Scene(kappa=float(road[0]), road=np.asarray(road, np.float64),
                     motion=np.array(self.motion, dtype=np.float64), moving=np.array(self.moving),
                     prim_type=np.array(kinds, np.int64), prim_obj=np.array(objs, np.int64),
                     prim_off=np.array(offs, np.float64), prim_size=np.array(sizes, np.float64),
                     prim_mat=np.array(mats, np.int64), prim_colour=np.array(cols, np.float64),
                     prim_seed=np.array(seeds, np.int64), ego_motion=np.asarray(ego_motion, np.float64),
                     ego_shake=np.zeros((3, 2, 3)) if ego_shake is None else ego_shake,
                     ego_bob=np.zeros(2) if ego_bob is None else ego_bob, camera_height=float(camera_height),
                     lighting=lighting, ego_mode=ego_mode, sun_azimuth=float(sun_azimuth), labels=list(self.labels),
                     texture_contrast=float(texture_contrast))


_FACADES = np.array([[0.55, 0.45, 0.35], [0.45, 0.22, 0.16], [0.6, 0.6, 0.58], [0.75, 0.7, 0.6], [0.35, 0.37, 0.4],
                     [0.62, 0.52, 0.42]])
_CARS = np.array([[0.7, 0.05, 0.05], [0.05, 0.1, 0.4], [0.8, 0.8, 0.8], [0.1, 0.1, 0.1], [0.45, 0.45, 0.47],
                  [0.9, 0.7, 0.1], [0.1, 0.35, 0.15], [0.6, 0.6, 0.65]])


_RIMS = np.array([[0.65, 0.65, 0.67], [0.15, 0.15, 0.16], [0.45, 0.45, 0.47]])


def _vehicle(b: SceneBuilder, body: int, rng: np.random.Generator) -> None:
    """A car or a van: a painted body (panels, arches, plates: ``render.car_body``) on four wheels,
    a cabin with windows (or a van's windscreen), head and tail lights."""
    colour = _CARS[rng.integers(len(_CARS))]
    seed = int(rng.integers(1 << 30))
    z0 = R.BODY_CLEARANCE
    if rng.random() < 0.2:  # van / truck
        L, W, H = rng.uniform(5.0, 7.5), 2.2, rng.uniform(2.2, 3.0)
        b.prim(body, R.BOX, (0, 0, z0 + H / 2), (L / 2, W / 2, H / 2), R.M_CARBODY, colour, seed)
        b.prim(body, R.BOX, (L / 2 - 0.3, 0, 1.6), (0.32, W / 2 - 0.05, 0.4), R.M_CARGLASS, colour, seed + 1)
    else:
        L, W, H = rng.uniform(3.9, 4.8), rng.uniform(1.7, 1.9), rng.uniform(0.7, 0.85)
        b.prim(body, R.BOX, (0, 0, z0 + H / 2), (L / 2, W / 2, H / 2), R.M_CARBODY, colour, seed)
        cab = rng.uniform(0.45, 0.6) * L
        b.prim(body, R.BOX, (-0.1 * L, 0, z0 + H + 0.27), (cab / 2, W / 2 - 0.08, 0.27), R.M_CARGLASS, colour, seed + 1)
    lamp_z = z0 + min(H, 0.8) - 0.15
    for side in (-1, 1):
        y = side * (W / 2 - 0.3)
        b.prim(body, R.BOX, (L / 2 + 0.02, y, lamp_z), (0.03, 0.17, 0.06), R.M_LAMP, (0.9, 0.9, 0.85), seed + 2)
        b.prim(body, R.BOX, (-L / 2 - 0.02, y, lamp_z), (0.03, 0.15, 0.06), R.M_TAILLIGHT, (0.5, 0.05, 0.05), seed + 3)
    rim = _RIMS[seed % len(_RIMS)]  # from the seed, not a draw: the scene's other draws stay as they were
    xw = R.wheel_offset(L / 2)
    for x in (-xw, xw):
        for side in (-1, 1):  # the outer faces stand 2 cm proud of the body sides
            b.prim(body, R.WHEEL, (x, side * (W / 2 - 0.1), R.WHEEL_RADIUS), (R.WHEEL_RADIUS, 0.12, 0.0), R.M_TYRE,
                   rim, seed + 4)


def _pedestrian(b: SceneBuilder, body: int, rng: np.random.Generator) -> None:
    """Legs (trousers, shoes, a stride: ``render.legs``), a torso (a shirt or jacket, arms) and a head."""
    seed = int(rng.integers(1 << 30))
    scale = rng.uniform(0.9, 1.1)
    b.prim(body, R.CYLINDER, (0, 0, 0.43 * scale), (0.15, 0.15, 0.43 * scale), R.M_LEGS, rng.uniform(0.05, 0.4, 3), seed)
    b.prim(body, R.CYLINDER, (0, 0, 1.16 * scale), (0.21, 0.21, 0.31 * scale), R.M_CLOTH, rng.uniform(0.1, 0.8, 3), seed + 1)
    b.prim(body, R.SPHERE, (0, 0, 1.6 * scale), (0.12 * scale, 0, 0), R.M_SKIN, np.array([0.75, 0.55, 0.42]) * rng.uniform(0.5, 1.1),
           seed + 2)


def _cyclist(b: SceneBuilder, body: int, rng: np.random.Generator) -> None:
    """A bicycle (two tyres on rims with hubs, frame tubes, handlebar) and its rider (legs, torso, helmet)."""
    seed = int(rng.integers(1 << 30))
    frame = rng.uniform(0.1, 0.7, 3)
    r = 0.34
    for x in (-0.52, 0.52):
        b.prim(body, R.WHEEL, (x, 0, r), (r, 0.018, r - 0.05), R.M_TYRE, (0.7, 0.7, 0.72), seed + 3)
        b.prim(body, R.WHEEL, (x, 0, r), (0.05, 0.04, 0.0), R.M_METAL, (0.5, 0.5, 0.52), seed + 4)
    for off, half in (((0.05, 0, 0.78), (0.3, 0.02, 0.02)), ((0.1, 0, 0.52), (0.3, 0.02, 0.02)),
                      ((-0.22, 0, 0.56), (0.02, 0.02, 0.24)), ((-0.37, 0, 0.36), (0.16, 0.015, 0.015)),
                      ((0.47, 0, 0.64), (0.02, 0.02, 0.3)), ((0.42, 0, 0.98), (0.02, 0.26, 0.02))):
        b.prim(body, R.BOX, off, half, R.M_METAL, frame, seed + 5)
    trousers = np.random.default_rng(seed).uniform(0.05, 0.4, 3)  # not a draw of ``rng`` (see _vehicle)
    b.prim(body, R.CYLINDER, (-0.12, 0, 0.6), (0.13, 0.13, 0.25), R.M_LEGS, trousers, seed)
    b.prim(body, R.CYLINDER, (-0.1, 0, 1.2), (0.2, 0.2, 0.35), R.M_CLOTH, rng.uniform(0.1, 0.8, 3), seed + 1)
    b.prim(body, R.SPHERE, (-0.05, 0, 1.7), (0.13, 0, 0), R.M_PAINT, rng.uniform(0.1, 0.9, 3), seed + 2)


@dataclass
class _Ego:
    """The ego's draws: lighting, mode, speed, lane, camera height, road curvature, handheld motion."""

    lighting: str
    mode: str
    speed: float
    lane: float
    camera_height: float
    kappa: float
    shake: np.ndarray
    bob: np.ndarray

    @property
    def motion(self) -> np.ndarray:
        x, y, _ = road_frame(self.kappa, 0.0, self.lane)
        return np.array([float(x), float(y), 0.0, 0.0, self.speed, lane_yaw_rate(self.kappa, self.lane, self.speed)])


def _draw_ego(cfg: SynthConfig, rng: np.random.Generator) -> _Ego:
    lighting = cfg.lighting if cfg.lighting != "mixed" else str(rng.choice(["day", "day", "dusk", "night"]))
    mode = cfg.ego_mode if cfg.ego_mode != "mixed" else ("handheld" if rng.random() < 0.2 else "driving")
    if mode == "driving":
        speed = 0.0 if rng.random() < 0.05 else rng.uniform(0.2, 1.0) * cfg.ego_speed_max_mps
        ego_l = -LANE_WIDTH * (0.5 if rng.random() < 0.5 else 1.5)
        cam_h = cfg.camera_height_m
    else:
        speed = rng.uniform(0.5, 2.0)
        ego_l = -(ROAD_HALF_WIDTH + SIDEWALK_WIDTH / 2)
        cam_h = cfg.camera_height_m - 0.2
    kappa = 0.0
    if rng.random() < cfg.turn_probability:
        k_max = min(1 / 40.0, cfg.max_lateral_accel_mps2 / max(speed, 1.0) ** 2)
        kappa = float(rng.choice([-1, 1]) * rng.uniform(0.2, 1.0) * k_max)
    shake = np.zeros((3, 2, 3))
    bob = np.zeros(2)
    if mode == "handheld":
        amp = np.deg2rad(cfg.handheld_shake_deg)
        for axis in range(3):
            shake[axis, 0] = (amp * rng.uniform(0.3, 1.0), rng.uniform(0.8, 2.0), rng.uniform(0, 2 * np.pi))
            shake[axis, 1] = (amp * rng.uniform(0.1, 0.4), rng.uniform(3.0, 6.0), rng.uniform(0, 2 * np.pi))
        bob = np.array([0.02, 2.0 * speed])
    return _Ego(lighting, mode, speed, ego_l, cam_h, kappa, shake, bob)


class _Street:
    """A sequence's street while it is furnished: the ego, the stretch of road it covers, the optional
    crossing, and the builder; one ``add_*`` per kind of actor. They draw from ``rng`` in the order
    :func:`make_scene` calls them (the scene is a pure function of the draws)."""

    def __init__(self, cfg: SynthConfig, rng: np.random.Generator, ego: _Ego, duration_s: float,
                 seed_key: tuple[int, int] = (0, 0)):
        self.cfg, self.rng, self.ego, self.duration = cfg, rng, ego, duration_s
        self.seed_key = seed_key  # (seed, sequence): the root of the optional actors' own streams
        self.b = SceneBuilder()
        self.s_lo, self.s_hi = -15.0, ego.speed * duration_s + 130.0
        self.crossing_s = rng.uniform(25.0, 60.0) + ego.speed * duration_s * 0.5 if rng.random() < 0.6 else None
        self.span = (self.s_hi - self.s_lo) / 100.0  # in 100 m, for the per-100 m densities
        self.s_mid_ego = ego.speed * duration_s / 2
        self.driving = ego.mode == "driving" and ego.speed > 0.5

    def on_road(self, s, lat) -> tuple[float, float, float]:
        x, y, yaw = road_frame(self.ego.kappa, s, lat)
        return float(x), float(y), float(yaw)

    def near_crossing(self, s, margin) -> bool:
        return self.crossing_s is not None and abs(s - self.crossing_s) < margin

    def crossing(self, label: str, s: float, l_at: float, t_at: float, w: float, clearance: float) -> int:
        """A body crossing the road at station ``s`` with lateral velocity ``w``, at ``l_at`` at ``t_at``;
        moved sideways if it would stand within ``clearance`` of the ego's lane when the ego passes."""
        if self.driving:
            t_ego = s / self.ego.speed
            gap = l_at + w * (t_ego - t_at) - self.ego.lane
            if abs(gap) < clearance:
                l_at += math.copysign(clearance, gap) - gap
        x, y, yaw = self.on_road(s, l_at - w * t_at)
        return self.b.body(label, x, y, yaw + math.copysign(np.pi / 2, w), abs(w))

    def add_kerbs(self) -> None:
        """Short overlapping boxes along both road edges (they fill the step to the sidewalk)."""
        b, rng, seg = self.b, self.rng, 4.0
        for side in (-1, 1):
            for s in np.arange(self.s_lo, self.s_hi, seg):
                if self.near_crossing(s + seg / 2, 7.0):
                    continue
                x, y, yaw = self.on_road(s + seg / 2, side * (ROAD_HALF_WIDTH + 0.1))
                idx = b.body("kerb", x, y, yaw)
                b.prim(idx, R.BOX, (0, 0, KERB_HEIGHT / 2), (seg / 2 + 0.05, 0.1, KERB_HEIGHT / 2), R.M_CONCRETE,
                       (0.5, 0.5, 0.48), int(rng.integers(1 << 30)))

    def add_facades(self) -> None:
        b, rng = self.b, self.rng
        for side in (-1, 1):
            s = self.s_lo + rng.uniform(0, 5)
            while s < self.s_hi:
                length, depth, height = rng.uniform(8, 25), rng.uniform(8, 15), rng.uniform(6, 30)
                if not self.near_crossing(s + length / 2, 8.0 + length / 2):
                    setback = rng.uniform(0.0, 4.0)
                    x, y, yaw = self.on_road(s + length / 2,
                                             side * (ROAD_HALF_WIDTH + SIDEWALK_WIDTH + setback + depth / 2))
                    idx = b.body("building", x, y, yaw)
                    b.prim(idx, R.BOX, (0, 0, height / 2), (length / 2, depth / 2, height / 2), R.M_FACADE,
                           _FACADES[rng.integers(len(_FACADES))] * rng.uniform(0.8, 1.1), int(rng.integers(1 << 30)))
                s += length + (rng.uniform(0, 8) if rng.random() < 0.5 else 0.3)

    def add_poles_and_trees(self) -> None:
        """Poles with lamps, then trees, on each sidewalk in turn."""
        b, rng = self.b, self.rng
        for side in (-1, 1):
            for s in np.arange(self.s_lo + rng.uniform(0, 20), self.s_hi, rng.uniform(18, 30)):
                if self.near_crossing(s, 6.0):
                    continue
                x, y, yaw = self.on_road(s, side * (ROAD_HALF_WIDTH + 0.6))
                idx = b.body("pole", x, y, yaw)
                h = rng.uniform(4.5, 7.0)
                b.prim(idx, R.CYLINDER, (0, 0, h / 2), (0.09, 0.09, h / 2), R.M_METAL, (0.3, 0.32, 0.33),
                       int(rng.integers(1 << 30)))
                b.prim(idx, R.BOX, (0, -side * 0.6, h), (0.25, 0.6, 0.08), R.M_LAMP, (0.7, 0.7, 0.7), 0)
            for s in np.arange(self.s_lo + rng.uniform(0, 12), self.s_hi, rng.uniform(9, 20)):
                if self.near_crossing(s, 6.0) or rng.random() < 0.3:
                    continue
                x, y, yaw = self.on_road(s, side * (ROAD_HALF_WIDTH + SIDEWALK_WIDTH - 0.8))
                idx = b.body("tree", x, y, yaw)
                trunk, crown = rng.uniform(1.8, 3.0), rng.uniform(1.3, 2.3)
                b.prim(idx, R.CYLINDER, (0, 0, trunk / 2), (0.17, 0.17, trunk / 2), R.M_BARK, (0.3, 0.22, 0.15),
                       int(rng.integers(1 << 30)))
                b.prim(idx, R.SPHERE, (0, 0, trunk + crown * 0.8), (crown, 0, 0), R.M_FOLIAGE,
                       np.array([0.12, 0.3, 0.08]) * rng.uniform(0.7, 1.3), int(rng.integers(1 << 30)))

    def add_parked_vehicles(self) -> None:
        """On the parking strips, either way round."""
        rng = self.rng
        for _ in range(rng.poisson(self.cfg.parked_vehicles_per_100m * self.span)):
            s = rng.uniform(self.s_lo, self.s_hi)
            side = rng.choice([-1, 1])
            if self.near_crossing(s, 8.0):
                continue
            x, y, yaw = self.on_road(s, side * (ROAD_HALF_WIDTH - 1.1))
            _vehicle(self.b, self.b.body("parked vehicle", x, y, yaw + (np.pi if rng.random() < 0.5 else 0.0)), rng)

    def add_moving_vehicles(self) -> None:
        """Oncoming and overtaking (other lanes, in view mid-sequence), and leading (the ego's lane,
        ahead, never slower than the ego, so never run into). ``stopped_vehicle_share`` of the oncoming
        ones stand still instead, at the station they would pass mid-sequence (in view then)."""
        rng, ego, v_max = self.rng, self.ego, self.cfg.object_speed_max_mps
        share = self.cfg.stopped_vehicle_share  # from its own stream: the other draws stay as without it
        stops = np.random.default_rng(np.random.SeedSequence([*self.seed_key, 0x5709])) if share > 0 else None
        for _ in range(rng.poisson(self.cfg.moving_vehicles_per_100m * self.span)):
            kind = rng.choice(["oncoming", "overtaking", "leading"])
            lanes = [-0.5 * LANE_WIDTH, -1.5 * LANE_WIDTH]
            if kind == "oncoming":
                lat, v = LANE_WIDTH * rng.choice([0.5, 1.5]), -rng.uniform(0.3, 1.0) * v_max
                s0 = self.s_mid_ego + rng.uniform(8, 70) - v * self.duration / 2
            elif kind == "overtaking":
                lat = max(lanes, key=lambda l_: abs(l_ - ego.lane))
                v = min(v_max, ego.speed + rng.uniform(1, 8))
                s0 = self.s_mid_ego + rng.uniform(-10, 10) - v * self.duration / 2
            else:
                lat = ego.lane if ego.mode == "driving" else lanes[rng.integers(2)]
                v = ego.speed * rng.uniform(1.0, 1.15) if ego.mode == "driving" else rng.uniform(0.3, 1.0) * v_max
                s0 = rng.uniform(8, 70)
            label = f"{kind} vehicle"
            if stops is not None and kind == "oncoming" and stops.random() < share:
                label, s0, flip, v = "stopped vehicle", s0 + v * self.duration / 2, True, 0.0
            else:
                flip = v < 0
            x, y, yaw = self.on_road(s0, lat)
            heading = yaw + (np.pi if flip else 0.0)
            _vehicle(self.b, self.b.body(label, x, y, heading, abs(v), lane_yaw_rate(ego.kappa, lat, v)), rng)

    def add_pedestrians(self) -> None:
        """Walking along the sidewalks, or crossing (at the crossing, or anywhere)."""
        rng, ego = self.rng, self.ego
        for _ in range(rng.poisson(self.cfg.pedestrians_per_100m * self.span)):
            v = rng.uniform(0.8, 1.8)
            if rng.random() < 0.4:
                s = (self.crossing_s if self.crossing_s is not None and rng.random() < 0.6
                     else self.s_mid_ego + rng.uniform(10, 50))
                side = rng.choice([-1, 1])
                body = self.crossing("crossing pedestrian", s + rng.uniform(-3, 3),
                                     side * ROAD_HALF_WIDTH * rng.uniform(0, 1.2),
                                     rng.uniform(0.2, 0.8) * self.duration, -side * v, 1.4)
            else:
                side, direction = rng.choice([-1, 1]), rng.choice([-1, 1])
                lat = side * (ROAD_HALF_WIDTH + rng.uniform(0.8, SIDEWALK_WIDTH - 0.4))
                if ego.mode == "handheld" and abs(lat - ego.lane) < 0.8:  # not through the walking ego
                    lat = ego.lane + math.copysign(0.8, lat - ego.lane)
                x, y, yaw = self.on_road(rng.uniform(self.s_lo, self.s_hi), lat)
                body = self.b.body("walking pedestrian", x, y, yaw + (np.pi if direction < 0 else 0.0), v,
                                   lane_yaw_rate(ego.kappa, lat, direction * v))
            _pedestrian(self.b, body, rng)

    def add_standing_pedestrians(self) -> None:
        """Pedestrians standing still on the sidewalks, or at the kerb of the crossing as if waiting.
        From their own random stream, so that a scene with them is the same scene plus them."""
        rate = self.cfg.standing_pedestrians_per_100m
        if rate <= 0:
            return
        rng = np.random.default_rng(np.random.SeedSequence([*self.seed_key, 0x57A4]))
        for _ in range(rng.poisson(rate * self.span)):
            side = rng.choice([-1, 1])
            if self.crossing_s is not None and rng.random() < 0.3:
                s, lat = self.crossing_s + rng.uniform(-3, 3), side * (ROAD_HALF_WIDTH + rng.uniform(0.3, 0.8))
            else:
                s = rng.uniform(self.s_lo, self.s_hi)
                lat = side * (ROAD_HALF_WIDTH + rng.uniform(0.8, SIDEWALK_WIDTH - 0.4))
            if self.ego.mode == "handheld" and abs(lat - self.ego.lane) < 0.8:  # not where the walking ego passes
                lat = self.ego.lane + math.copysign(0.8, lat - self.ego.lane)
            x, y, yaw = self.on_road(s, lat)
            _pedestrian(self.b, self.b.body("standing pedestrian", x, y, yaw + rng.uniform(0, 2 * np.pi)), rng)

    def add_cyclists(self) -> None:
        """On the outer lanes' edges, or crossing at the crossing."""
        rng = self.rng
        for _ in range(rng.poisson(self.cfg.cyclists_per_100m * self.span)):
            v = rng.uniform(3.0, min(9.0, max(3.0, self.cfg.object_speed_max_mps)))
            if self.crossing_s is not None and rng.random() < 0.3:
                body = self.crossing("crossing cyclist", self.crossing_s + rng.uniform(-2, 2), -ROAD_HALF_WIDTH * 1.3,
                                     0.0, v, 2.0)
            else:
                lat = (2 * LANE_WIDTH - 0.4) * rng.choice([1, -1])  # the outer lane's edge
                direction = 1 if lat < 0 else -1
                x, y, yaw = self.on_road(self.s_mid_ego + rng.uniform(-5, 40) - direction * v * self.duration / 2, lat)
                body = self.b.body("cyclist", x, y, yaw + (np.pi if direction < 0 else 0.0), v,
                                   lane_yaw_rate(self.ego.kappa, lat, direction * v))
            _cyclist(self.b, body, rng)

    def add_crossing_vehicle(self) -> None:
        """Sometimes, a vehicle through the intersection."""
        rng = self.rng
        if self.crossing_s is not None and rng.random() < 0.7:
            v, side = rng.uniform(0.3, 1.0) * self.cfg.object_speed_max_mps, rng.choice([-1, 1])
            body = self.crossing("crossing vehicle", self.crossing_s + side * 1.6, 0.0,
                                 rng.uniform(0.2, 0.8) * self.duration, side * v, 3.5)
            _vehicle(self.b, body, rng)


def make_scene(cfg: SynthConfig, seed: int, sequence: int, duration_s: float) -> Scene:
    """The scene of one sequence; a pure function of (config, seed, sequence index)."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(sequence), 0x5C3E]))
    ego = _draw_ego(cfg, rng)
    street = _Street(cfg, rng, ego, duration_s, (int(seed), int(sequence)))
    for add in (street.add_kerbs, street.add_facades, street.add_poles_and_trees, street.add_parked_vehicles,
                street.add_moving_vehicles, street.add_pedestrians, street.add_cyclists, street.add_crossing_vehicle,
                street.add_standing_pedestrians):
        add()
    road = np.array([ego.kappa, ROAD_HALF_WIDTH, SIDEWALK_WIDTH, LANE_WIDTH, KERB_HEIGHT, float(rng.integers(1 << 20))])
    return street.b.build(road, ego.motion, ego.camera_height, ego.lighting, ego.mode,
                          sun_azimuth=float(rng.uniform(0, 2 * np.pi)), ego_shake=ego.shake, ego_bob=ego.bob,
                          texture_contrast=cfg.texture_contrast)
