"""Frame interpolation for ordinary video, so the simulator sees at most ~1 px of motion per sample.

OpenCV's DIS optical flow gives the forward and backward flow of each frame pair; intermediate
frames blend both frames warped to the intermediate time. The number of intermediates is chosen
per pair from the largest flow magnitude.
"""

from __future__ import annotations

import math
from typing import Iterator

import cv2
import numpy as np

from eventdc.errors import EventDCError


def _to_u8(frame: np.ndarray) -> np.ndarray:
    return np.clip(np.round(frame * 255.0), 0, 255).astype(np.uint8)


def _warp(img: np.ndarray, grid: tuple[np.ndarray, np.ndarray], flow: np.ndarray, scale: float) -> np.ndarray:
    xs, ys = grid
    return cv2.remap(img, xs + scale * flow[..., 0], ys + scale * flow[..., 1], cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REPLICATE)


def interpolate_frames(frames: np.ndarray, timestamps_us: np.ndarray, max_px: float = 1.0,
                       max_steps: int = 64) -> Iterator[tuple[np.ndarray, int]]:
    """Yield (frame, t_us) with intermediates inserted so no pixel moves more than ``max_px``.

    ``frames``: T x H x W float32 linear intensity in [0, 1]. The original frames are yielded too.
    """
    frames = np.asarray(frames, dtype=np.float32)
    timestamps_us = np.asarray(timestamps_us, dtype=np.int64)
    if frames.ndim != 3 or len(frames) != len(timestamps_us):
        raise EventDCError(f"need T x H x W frames and T timestamps, got {frames.shape} and {len(timestamps_us)}")
    if np.any(np.diff(timestamps_us) <= 0):
        i = int(np.flatnonzero(np.diff(timestamps_us) <= 0)[0]) + 1
        raise EventDCError(f"frame timestamps must increase strictly: frame {i} is at {timestamps_us[i]} us, "
                           f"frame {i - 1} at {timestamps_us[i - 1]} us")
    dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM)
    h, w = frames.shape[1:]
    grid = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    if len(frames):
        yield frames[0], int(timestamps_us[0])
    for i in range(len(frames) - 1):
        a, b = frames[i], frames[i + 1]
        ua, ub = _to_u8(a), _to_u8(b)
        fwd = dis.calc(ua, ub, None)  # a(x) ~ b(x + fwd)
        bwd = dis.calc(ub, ua, None)
        peak = float(np.sqrt((fwd ** 2).sum(-1)).max()) if fwd.size else 0.0
        steps = min(max_steps, max(1, math.ceil(peak / max_px)))
        t0, t1 = int(timestamps_us[i]), int(timestamps_us[i + 1])
        for k in range(1, steps):
            s = k / steps
            # The frame at fraction s samples a at x + s*bwd(x) and b at x + (1-s)*fwd(x); taking the
            # flow at the target pixel is accurate for the small steps used here.
            from_a = _warp(a, grid, bwd, s)
            from_b = _warp(b, grid, fwd, 1.0 - s)
            t_k = t0 + int(round(s * (t1 - t0)))
            if t0 < t_k < t1:
                yield (1.0 - s) * from_a + s * from_b, t_k
        yield b, t1
