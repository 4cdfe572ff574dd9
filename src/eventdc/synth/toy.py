"""A minimal dynamic scene: a textured wall and a textured box moving in front of it.

It shows the two effects EventDC is about on a scale that runs in seconds: the box is motion
blurred in RGB (exposure integrated over sub-frames), and its LiDAR points lag behind it (the
sweep is taken ``lidar_latency_us`` before the image). Events come from the simulator, fed the
scene's log luminance at 1 kHz over the event window. Depth is exact by construction.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np

from eventdc.datasets.layout import DatasetWriter, frame_name, make_meta
from eventdc.events.simulator import EventSimulator
from eventdc.events.stream import concatenate


@dataclass
class ToySceneConfig:
    width: int = 192
    height: int = 96
    wall_depth_m: float = 20.0
    box_depth_m: float = 8.0
    box_size_px: tuple[int, int] = (48, 40)  # width, height
    box_speed_px_s: float = 300.0
    exposure_us: int = 20_000
    lidar_latency_us: int = 30_000
    lidar_row_step: int = 4
    lidar_col_step: int = 2
    frame_rate_hz: float = 10.0
    event_window_us: int = 15_000
    event_rate_hz: float = 2000.0
    seed: int = 0


class ToyScene:
    def __init__(self, cfg: ToySceneConfig):
        self.cfg = cfg
        rng = np.random.default_rng(cfg.seed)
        H, W = cfg.height, cfg.width
        self.wall = self._texture(rng, H, W + 400, 4.0, 0.25, 0.75)
        self.box_tex = self._texture(rng, cfg.box_size_px[1], cfg.box_size_px[0], 2.0, 0.05, 0.95)
        f = 0.9 * W
        self.K = np.array([[f, 0, (W - 1) / 2], [0, f, (H - 1) / 2], [0, 0, 1]], np.float64)

    @staticmethod
    def _texture(rng, h, w, blur, lo, hi):
        tex = cv2.GaussianBlur(rng.random((h, w)).astype(np.float32), (0, 0), blur)
        tex = (tex - tex.min()) / max(float(tex.max() - tex.min()), 1e-6)
        return (lo + (hi - lo) * tex).astype(np.float32)

    def box_x(self, t_us: float) -> float:
        return 10.0 + self.cfg.box_speed_px_s * t_us * 1e-6

    def render(self, t_us: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Linear intensity, z-depth (m) and moving-object mask at time ``t_us``."""
        cfg = self.cfg
        H, W = cfg.height, cfg.width
        intensity = self.wall[:, :W].copy()
        depth = np.full((H, W), cfg.wall_depth_m, np.float32)
        bw, bh = cfg.box_size_px
        x0, y0 = self.box_x(t_us), (H - bh) / 2
        # Sub-pixel placement by warping the box texture, so motion is continuous in time.
        M = np.float32([[1, 0, x0], [0, 1, y0]])
        box = cv2.warpAffine(self.box_tex, M, (W, H), flags=cv2.INTER_LINEAR)
        cover = cv2.warpAffine(np.ones_like(self.box_tex), M, (W, H), flags=cv2.INTER_LINEAR)
        intensity = (1 - cover) * intensity + box
        mask = cover >= 0.5
        depth[mask] = cfg.box_depth_m
        return intensity, depth, mask

    def rgb(self, t_mid_us: float, subframes: int = 16) -> np.ndarray:
        """8-bit RGB integrated over the exposure centred at ``t_mid_us`` (true motion blur)."""
        ts = t_mid_us + (np.arange(subframes) + 0.5) / subframes * self.cfg.exposure_us - self.cfg.exposure_us / 2
        lin = np.mean([self.render(t)[0] for t in ts], axis=0)
        grey = np.clip(lin, 0, 1) ** (1 / 2.2) * 255
        tint = np.array([1.0, 0.95, 0.85], np.float32)
        return np.clip(np.round(grey[..., None] * tint), 0, 255).astype(np.uint8)

    def sparse(self, t_mid_us: float) -> np.ndarray:
        """LiDAR-like sparse depth: GT of the scene ``lidar_latency_us`` earlier, on a beam grid."""
        cfg = self.cfg
        _, depth, _ = self.render(t_mid_us - cfg.lidar_latency_us)
        sparse = np.zeros_like(depth)
        sparse[::cfg.lidar_row_step, ::cfg.lidar_col_step] = depth[::cfg.lidar_row_step, ::cfg.lidar_col_step]
        return sparse

    def events(self, t_mid_us: int):
        cfg = self.cfg
        sim = EventSimulator(cfg.height, cfg.width, "clean", seed=cfg.seed)
        dt = int(round(1e6 / cfg.event_rate_hz))
        ts = np.arange(t_mid_us - cfg.event_window_us, t_mid_us + cfg.event_window_us + 1, dt)
        return concatenate([sim.step(self.render(t)[0], int(t)) for t in ts])


def write_toy_dataset(root, num_frames: int = 6, cfg: ToySceneConfig | None = None) -> None:
    """Write one toy sequence in the eventdc layout (all samples in every split)."""
    cfg = cfg or ToySceneConfig()
    scene = ToyScene(cfg)
    meta = make_meta("toy", cfg.width, cfg.height, (-cfg.event_window_us, cfg.event_window_us),
                     sensors={"camera": "pinhole, shared by RGB and events", "lidar": "beam grid, latency-shifted"},
                     generator={"name": "eventdc.synth.toy", **asdict(cfg)})
    writer = DatasetWriter(root, meta)
    seq = writer.sequence("toy_000", scene.K)
    period = int(round(1e6 / cfg.frame_rate_hz))
    stamps = [cfg.event_window_us + i * period for i in range(num_frames)]
    chunks = []
    for i, t in enumerate(stamps):
        _, gt, mask = scene.render(t)
        seq.add_sample(i, scene.rgb(t), scene.sparse(t), gt, t, motion=mask.astype(np.uint8) * 255)
        chunks.append(scene.events(t))
    seq.write_events(chunks)
    keys = [f"toy_000/{frame_name(i)}" for i in range(num_frames)]
    writer.write_splits({"train": keys, "val": keys, "test": keys})
    writer.finish()
