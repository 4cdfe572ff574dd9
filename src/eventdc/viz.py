"""Pictures: colourised depth, error maps, event frames, and labelled panels written as PNG.

Fixed ranges, so colours mean the same in every picture: depth 0-80 m (turbo, near = blue...
far = red), absolute error 0-2 m (inferno), invalid pixels black.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Sequence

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


# -- line plots (OpenCV: matplotlib is not a dependency) ------------------------------------------
PLOT_COLOURS = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75))


def nice_ticks(lo: float, hi: float, count: int = 5) -> list[float]:
    """About ``count`` round tick values (1, 2 or 5 times a power of ten apart) covering [lo, hi]."""
    if not (np.isfinite(lo) and np.isfinite(hi)):
        raise EventDCError(f"tick range must be finite, got [{lo}, {hi}]")
    if hi <= lo:
        return [float(lo)]
    raw = (hi - lo) / max(count - 1, 1)
    power = 10.0 ** np.floor(np.log10(raw))
    step = min((m * power for m in (1, 2, 5, 10)), key=lambda s: abs(s - raw))
    first = np.floor(lo / step + 1e-9) * step
    ticks = np.arange(first, hi + step * 0.5, step)
    return [float(round(t / step) * step) for t in ticks]


def _tick_text(value: float) -> str:
    if float(value).is_integer() and abs(value) < 1e7:
        return str(int(value))  # 25000, not 2.5e+04
    return f"{value:.4g}"


@dataclass(frozen=True)
class Series:
    """One line of ``line_plot``: points (a non-finite y breaks the line), colour index, dashed or solid."""

    label: str
    xs: Sequence[float]
    ys: Sequence[float]
    colour: int | None = None  # index into PLOT_COLOURS; None: the series' position
    dashed: bool = False


def _segment(img: np.ndarray, p0: tuple[int, int], p1: tuple[int, int], colour, dashed: bool, dash: int = 7) -> None:
    if not dashed:
        cv2.line(img, p0, p1, colour, 2, cv2.LINE_AA)
        return
    length = float(np.hypot(p1[0] - p0[0], p1[1] - p0[1]))
    for s in np.arange(0.0, length, 2 * dash):
        a, b = s / max(length, 1e-9), min(s + dash, length) / max(length, 1e-9)
        q0 = (int(round(p0[0] + a * (p1[0] - p0[0]))), int(round(p0[1] + a * (p1[1] - p0[1]))))
        q1 = (int(round(p0[0] + b * (p1[0] - p0[0]))), int(round(p0[1] + b * (p1[1] - p0[1]))))
        cv2.line(img, q0, q1, colour, 2, cv2.LINE_AA)


def line_plot(series: Sequence[Series | tuple], *, title: str = "", x_label: str = "", y_label: str = "",
              x_ticks: list[tuple[float, str]] | None = None, y_range: tuple[float, float] | None = None,
              size: tuple[int, int] = (640, 400), legend: bool = True) -> np.ndarray:
    """A line chart as an H x W x 3 uint8 RGB image (axes, ticks, labels, legend under the axes).

    ``series``: :class:`Series` or ``(label, xs, ys)`` tuples, drawn with markers; a non-finite y breaks
    its line. ``x_ticks``: (value, text) pairs (e.g. categories; default: round values). ``y_range``
    fixes the y axis (default: the data's range, padded)."""
    lines = [s if isinstance(s, Series) else Series(*s) for s in series]
    if not lines:
        raise EventDCError("line_plot needs at least one series")
    width, height = size
    xs_all, ys_all = [], []
    for s in lines:
        if len(s.xs) != len(s.ys):
            raise EventDCError(f"series {s.label!r}: {len(s.xs)} x values but {len(s.ys)} y values")
        xs_all += [float(x) for x in s.xs]
        ys_all += [float(y) for y in s.ys if np.isfinite(y)]
    if not xs_all:
        raise EventDCError("line_plot: the series have no points")
    x_lo, x_hi = min(xs_all), max(xs_all)
    if x_ticks:
        x_lo, x_hi = min(x_lo, *(t for t, _ in x_ticks)), max(x_hi, *(t for t, _ in x_ticks))
    if x_hi == x_lo:
        x_lo, x_hi = x_lo - 1.0, x_hi + 1.0
    pad_x = 0.04 * (x_hi - x_lo)  # markers at the ends stay inside the frame
    x_lo, x_hi = x_lo - pad_x, x_hi + pad_x
    if y_range is not None:
        y_lo, y_hi = map(float, y_range)
    elif ys_all:
        y_lo, y_hi = min(ys_all), max(ys_all)
        span = (y_hi - y_lo) or max(abs(y_hi), 1.0)
        y_lo, y_hi = y_lo - 0.08 * span, y_hi + 0.08 * span
    else:
        y_lo, y_hi = 0.0, 1.0
    if y_hi <= y_lo:
        raise EventDCError(f"y_range must increase, got {y_range}")

    font, black, grey = cv2.FONT_HERSHEY_SIMPLEX, (0, 0, 0), (225, 225, 225)
    colour_of = lambda k, s: PLOT_COLOURS[(k if s.colour is None else s.colour) % len(PLOT_COLOURS)]
    # Legend entries flow left to right under the x label, wrapping: lay them out first.
    entries, x, row = [], 10, 0
    for k, s in enumerate(lines if legend else []):
        w = 30 + cv2.getTextSize(s.label, font, 0.42, 1)[0][0] + 18
        if x + w > width - 10 and x > 10:
            x, row = 10, row + 1
        entries.append((x, row, k, s))
        x += w
    legend_h = 18 * (row + 1) + 4 if entries else 0
    img = np.full((height, width, 3), 255, np.uint8)
    left, right, top, bottom = 72, width - 16, 34 if title else 14, height - 50 - legend_h
    if bottom - top < 20:
        raise EventDCError(f"plot of {width}x{height} is too small for its {len(lines)} legend entries")
    to_px = lambda x, y: (int(round(left + (x - x_lo) / (x_hi - x_lo) * (right - left))),
                          int(round(bottom - (y - y_lo) / (y_hi - y_lo) * (bottom - top))))
    for t in nice_ticks(y_lo, y_hi):
        if not y_lo <= t <= y_hi:
            continue
        _, py = to_px(x_lo, t)
        cv2.line(img, (left, py), (right, py), grey, 1)
        text = _tick_text(t)
        (tw, th), _ = cv2.getTextSize(text, font, 0.4, 1)
        cv2.putText(img, text, (left - 6 - tw, py + th // 2), font, 0.4, black, 1, cv2.LINE_AA)
    for t, text in x_ticks or [(t, _tick_text(t)) for t in nice_ticks(x_lo, x_hi) if x_lo <= t <= x_hi]:
        px, _ = to_px(t, y_lo)
        cv2.line(img, (px, bottom), (px, bottom + 4), black, 1)
        (tw, th), _ = cv2.getTextSize(text, font, 0.4, 1)
        tx = min(max(px - tw // 2, 2), width - tw - 2)  # long labels at the ends stay in the image
        cv2.putText(img, text, (tx, bottom + 8 + th), font, 0.4, black, 1, cv2.LINE_AA)
    cv2.rectangle(img, (left, top), (right, bottom), black, 1)
    if title:
        (tw, _), _ = cv2.getTextSize(title, font, 0.5, 1)
        cv2.putText(img, title, ((left + right - tw) // 2, top - 12), font, 0.5, black, 1, cv2.LINE_AA)
    if x_label:
        (tw, _), _ = cv2.getTextSize(x_label, font, 0.45, 1)
        cv2.putText(img, x_label, ((left + right - tw) // 2, bottom + 40), font, 0.45, black, 1, cv2.LINE_AA)
    if y_label:  # drawn horizontally, then turned to read bottom-up along the axis
        (tw, th), _ = cv2.getTextSize(y_label, font, 0.45, 1)
        strip = np.full((th + 8, tw + 4, 3), 255, np.uint8)
        cv2.putText(strip, y_label, (2, th + 2), font, 0.45, black, 1, cv2.LINE_AA)
        strip = cv2.rotate(strip, cv2.ROTATE_90_COUNTERCLOCKWISE)
        y0 = max(0, (top + bottom - strip.shape[0]) // 2)
        h = min(strip.shape[0], height - y0)
        img[y0:y0 + h, 4:4 + strip.shape[1]] = strip[:h]
    for k, s in enumerate(lines):
        colour = colour_of(k, s)
        prev = None
        for x, y in zip(s.xs, s.ys):
            if not np.isfinite(y):
                prev = None
                continue
            p = to_px(float(x), float(np.clip(y, y_lo, y_hi)))
            if prev is not None:
                _segment(img, prev, p, colour, s.dashed)
            cv2.circle(img, p, 3, colour, -1, cv2.LINE_AA)
            prev = p
    for x, row, k, s in entries:
        y = height - legend_h + 14 + 18 * row
        colour = colour_of(k, s)
        _segment(img, (x, y - 4), (x + 24, y - 4), colour, s.dashed)
        cv2.putText(img, s.label, (x + 30, y), font, 0.42, black, 1, cv2.LINE_AA)
    return img
