"""Pictures: colourised depth, error maps, event frames, and labelled panels written as PNG.

Fixed ranges, so colours mean the same in every picture: depth 0-80 m (turbo, near = blue...
far = red), absolute error 0-2 m (inferno), invalid pixels black.
"""

from __future__ import annotations

import os

import cv2
import numpy as np

from eventdc.errors import EventDCError
from eventdc.io import write_rgb

DEPTH_RANGE_M = (0.0, 80.0)
ERROR_RANGE_M = (0.0, 2.0)


def _colormap(values: np.ndarray, valid: np.ndarray, lo: float, hi: float, cmap: int) -> np.ndarray:
    norm = np.clip((np.nan_to_num(values) - lo) / max(hi - lo, 1e-9), 0, 1)
    bgr = cv2.applyColorMap(np.round(norm * 255).astype(np.uint8), cmap)
    rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    rgb[~valid] = 0
    return rgb


def colorize_depth(depth_m: np.ndarray, depth_range: tuple[float, float] = DEPTH_RANGE_M) -> np.ndarray:
    """H x W metres -> H x W x 3 uint8 (turbo over ``depth_range``; 0 / non-finite = black)."""
    depth = np.asarray(depth_m, dtype=np.float32).squeeze()
    return _colormap(depth, np.isfinite(depth) & (depth > 0), *depth_range, cv2.COLORMAP_TURBO)


def colorize_sparse(depth_m: np.ndarray, depth_range: tuple[float, float] = DEPTH_RANGE_M,
                    radius: int = 1) -> np.ndarray:
    """Sparse depth with each point dilated to (2r+1)^2 pixels so it stays visible."""
    depth = np.asarray(depth_m, dtype=np.float32).squeeze()
    if radius > 0:
        kernel = np.ones((2 * radius + 1, 2 * radius + 1), np.uint8)
        # Dilating the inverse keeps the nearest point where neighbours overlap.
        inv = np.where(depth > 0, 1.0 / np.maximum(depth, 1e-6), 0).astype(np.float32)
        inv = cv2.dilate(inv, kernel)
        depth = np.where(inv > 0, 1.0 / np.maximum(inv, 1e-9), 0)
    return colorize_depth(depth, depth_range)


def error_map(pred_m: np.ndarray, gt_m: np.ndarray, error_range: tuple[float, float] = ERROR_RANGE_M) -> np.ndarray:
    """|pred - gt| on valid GT pixels (inferno over ``error_range``; no GT = black)."""
    pred, gt = np.asarray(pred_m, np.float32).squeeze(), np.asarray(gt_m, np.float32).squeeze()
    if pred.shape != gt.shape:
        raise EventDCError(f"prediction {pred.shape} and GT {gt.shape} differ in shape")
    return _colormap(np.abs(pred - gt), gt > 0, *error_range, cv2.COLORMAP_INFERNO)


def event_frame_image(events, height: int | None = None, width: int | None = None) -> np.ndarray:
    """Red/blue event frame (H x W x 3 uint8) of an EventStream."""
    from eventdc.events.representations import to_event_frame

    frame = to_event_frame(events.x, events.y, events.t, events.p, height or events.height, width or events.width)
    return np.round(np.asarray(frame).transpose(1, 2, 0) * 255).astype(np.uint8)


def _label(img: np.ndarray, text: str) -> np.ndarray:
    bar_h = max(14, img.shape[0] // 12)
    bar = np.full((bar_h, img.shape[1], 3), 32, np.uint8)
    scale = bar_h / 30.0
    cv2.putText(bar, text, (4, int(bar_h * 0.75)), cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 1, cv2.LINE_AA)
    return np.concatenate([bar, img], axis=0)


def compose_panel(tiles: list[tuple[str, np.ndarray]], columns: int | None = None) -> np.ndarray:
    """Labelled tiles (all the same size, H x W x 3 uint8) in a grid, ``columns`` per row."""
    if not tiles:
        raise EventDCError("no tiles to compose")
    shape = tiles[0][1].shape
    for label, img in tiles:
        if img.shape != shape or img.dtype != np.uint8:
            raise EventDCError(f"tile {label!r} is {img.dtype} {img.shape}, expected uint8 {shape}")
    columns = columns or len(tiles)
    labelled = [_label(img, label) for label, img in tiles]
    blank = np.zeros_like(labelled[0])
    rows = []
    for r in range(0, len(labelled), columns):
        row = labelled[r:r + columns]
        row += [blank] * (columns - len(row))
        rows.append(np.concatenate(row, axis=1))
    return np.concatenate(rows, axis=0)


def depth_panel(rgb: np.ndarray, events, sparse: np.ndarray, pred: np.ndarray, gt: np.ndarray,
                columns: int = 3) -> np.ndarray:
    """The standard panel: RGB | events | sparse | prediction | GT | error."""
    H, W = gt.shape[-2:]
    return compose_panel([
        ("RGB", np.asarray(rgb, np.uint8)),
        ("events", event_frame_image(events, H, W)),
        ("sparse", colorize_sparse(sparse)),
        ("prediction", colorize_depth(pred)),
        ("GT", colorize_depth(gt)),
        ("|error| 0-2 m", error_map(pred, gt)),
    ], columns)


def write_panel(path: str | os.PathLike, panel: np.ndarray) -> None:
    write_rgb(path, panel)
