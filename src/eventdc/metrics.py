"""Depth-completion metrics, one definition for the whole project.

Protocol (KITTI devkit): each metric is computed per image over its valid-GT pixels (gt > 0, inside
the optional [min_depth, max_depth] range), then averaged over images. Batch size and image order
therefore never change a result. Depths are in metres; predictions are clamped to at least ``eps``
(and into the evaluation range, when one is given) before the inverse and ratio metrics.

Units: RMSE/MAE in mm, iRMSE/iMAE in 1/km, REL unitless, delta thresholds in percent.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from eventdc.errors import EventDCError

METRIC_KEYS = ("rmse_mm", "mae_mm", "irmse_per_km", "imae_per_km", "rel",
               "delta_1_05", "delta_1_10", "delta_1_15", "delta_1_25")
DELTAS = (1.05, 1.10, 1.15, 1.25)
DEFAULT_DEPTH_BINS = ((0.0, 10.0), (10.0, 20.0), (20.0, 40.0), (40.0, 80.0))
EPS = 1e-3


def image_metrics(pred: np.ndarray, gt: np.ndarray, region: np.ndarray | None = None,
                  min_depth: float | None = None, max_depth: float | None = None,
                  eps: float = EPS) -> dict[str, float] | None:
    """Metrics of one image; ``None`` when it has no valid GT pixel in ``region``."""
    pred = np.asarray(pred, dtype=np.float64)
    gt = np.asarray(gt, dtype=np.float64)
    if pred.shape != gt.shape:
        raise EventDCError(f"prediction {pred.shape} and GT {gt.shape} differ in shape")
    valid = np.isfinite(gt) & (gt > 0)
    if min_depth is not None:
        valid &= gt >= min_depth
    if max_depth is not None:
        valid &= gt <= max_depth
    if region is not None:
        valid &= np.asarray(region, dtype=bool)
    if not valid.any():
        return None
    p, g = pred[valid], gt[valid]
    p = np.nan_to_num(p, nan=eps, posinf=max_depth or 1e6, neginf=eps)
    p = np.clip(p, max(eps, min_depth or eps), max_depth if max_depth is not None else np.inf)
    err = p - g
    inv_err = 1.0 / p - 1.0 / g
    ratio = np.maximum(p / g, g / p)
    out = {
        "rmse_mm": float(np.sqrt(np.mean(err ** 2)) * 1000.0),
        "mae_mm": float(np.mean(np.abs(err)) * 1000.0),
        "irmse_per_km": float(np.sqrt(np.mean(inv_err ** 2)) * 1000.0),
        "imae_per_km": float(np.mean(np.abs(inv_err)) * 1000.0),
        "rel": float(np.mean(np.abs(err) / g)),
    }
    for d in DELTAS:
        out[f"delta_{d:.2f}".replace(".", "_")] = float(np.mean(ratio < d) * 100.0)
    return out


@dataclass
class MetricAccumulator:
    """Per-image metrics averaged over images, for the regions all / dynamic / static / depth bins.

    ``dynamic`` and ``static`` need a motion mask (non-zero = moving); an image without one counts
    only in ``all`` and the depth bins.
    """

    min_depth: float | None = None
    max_depth: float | None = None
    depth_bins: tuple[tuple[float, float], ...] = DEFAULT_DEPTH_BINS
    eps: float = EPS
    _sums: dict[str, dict[str, float]] = field(default_factory=dict)
    _counts: dict[str, int] = field(default_factory=dict)

    def _add(self, region: str, values: dict[str, float] | None) -> None:
        if values is None:
            return
        sums = self._sums.setdefault(region, dict.fromkeys(METRIC_KEYS, 0.0))
        for k in METRIC_KEYS:
            sums[k] += values[k]
        self._counts[region] = self._counts.get(region, 0) + 1

    def add(self, pred: np.ndarray, gt: np.ndarray, motion: np.ndarray | None = None) -> dict:
        """Add one image (H x W metres); returns its per-region metrics."""
        pred, gt = np.squeeze(np.asarray(pred)), np.squeeze(np.asarray(gt))
        kw = dict(min_depth=self.min_depth, max_depth=self.max_depth, eps=self.eps)
        regions: dict[str, np.ndarray | None] = {"all": None}
        if motion is not None:
            moving = np.squeeze(np.asarray(motion)) > 0
            if moving.shape != gt.shape:
                raise EventDCError(f"motion mask {moving.shape} and GT {gt.shape} differ in shape")
            regions["dynamic"], regions["static"] = moving, ~moving
        for lo, hi in self.depth_bins:
            regions[f"depth_{lo:g}_{hi:g}m"] = (gt >= lo) & (gt < hi)
        result = {}
        for name, mask in regions.items():
            values = image_metrics(pred, gt, mask, **kw)
            self._add(name, values)
            if values is not None:
                result[name] = values
        return result

    def add_batch(self, pred, gt, motion=None) -> None:
        """Add a batch (B x 1 x H x W or B x H x W, numpy or torch): each image counts once."""
        to_np = lambda a: None if a is None else (a.detach().cpu().numpy() if hasattr(a, "detach") else np.asarray(a))
        pred, gt, motion = to_np(pred), to_np(gt), to_np(motion)
        for b in range(len(pred)):
            self.add(pred[b], gt[b], None if motion is None else motion[b])

    def result(self) -> dict[str, dict[str, float]]:
        """``{region: {metric: mean over images, "num_images": n}}``."""
        out = {}
        for region, sums in self._sums.items():
            n = self._counts[region]
            out[region] = {k: v / n for k, v in sums.items()}
            out[region]["num_images"] = n
        return out


def markdown_table(results: dict[str, dict[str, float]]) -> str:
    """Results as a markdown table, one row per region."""
    header = "| region | images | RMSE (mm) | MAE (mm) | iRMSE (1/km) | iMAE (1/km) | REL | δ<1.05 | δ<1.10 | δ<1.15 | δ<1.25 |"
    rows = [header, "|" + "---|" * 11]
    for region, m in results.items():
        rows.append(f"| {region} | {m['num_images']} | {m['rmse_mm']:.1f} | {m['mae_mm']:.1f} | "
                    f"{m['irmse_per_km']:.2f} | {m['imae_per_km']:.2f} | {m['rel']:.4f} | "
                    f"{m['delta_1_05']:.2f} | {m['delta_1_10']:.2f} | {m['delta_1_15']:.2f} | {m['delta_1_25']:.2f} |")
    return "\n".join(rows)


def comparison_table(results: dict[str, dict[str, dict[str, float]]], regions: tuple[str, ...] = ("all", "dynamic"),
                     metrics: tuple[str, ...] = ("rmse_mm", "mae_mm", "irmse_per_km", "delta_1_25")) -> str:
    """Methods side by side (``{method: results}``): one row per method, ``metrics`` of each region."""
    names = {"rmse_mm": "RMSE (mm)", "mae_mm": "MAE (mm)", "irmse_per_km": "iRMSE (1/km)",
             "imae_per_km": "iMAE (1/km)", "rel": "REL", "delta_1_05": "δ<1.05", "delta_1_10": "δ<1.10",
             "delta_1_15": "δ<1.15", "delta_1_25": "δ<1.25"}
    columns = [(r, m) for r in regions for m in metrics]
    rows = ["| method | " + " | ".join(f"{r} {names[m]}" for r, m in columns) + " |", "|" + "---|" * (1 + len(columns))]
    digits = {"rmse_mm": 1, "mae_mm": 1, "rel": 4}  # as markdown_table; 2 for the others
    for method, res in results.items():
        cell = lambda r, m: f"{res[r][m]:.{digits.get(m, 2)}f}" if r in res else "-"
        rows.append(f"| {method} | " + " | ".join(cell(r, m) for r, m in columns) + " |")
    return "\n".join(rows)


def _png_files(root: Path) -> list[Path]:
    return sorted(p.relative_to(root) for p in root.rglob("*.png") if not p.name.startswith("."))


def score_folders(pred_dir: str | os.PathLike, gt_dir: str | os.PathLike,
                  motion_dir: str | os.PathLike | None = None, **accumulator_options) -> dict:
    """Score uint16 depth PNGs in ``pred_dir`` against ``gt_dir``, paired by relative path."""
    from eventdc.io import read_depth, read_mask

    pred_dir, gt_dir = Path(pred_dir), Path(gt_dir)
    for d in (pred_dir, gt_dir) + ((Path(motion_dir),) if motion_dir else ()):
        if not d.is_dir():
            raise EventDCError("folder not found", d)
    gt_files = _png_files(gt_dir)
    if not gt_files:
        raise EventDCError("no PNG files", gt_dir)
    pred_files = set(_png_files(pred_dir))
    missing = [f for f in gt_files if f not in pred_files]
    if missing:
        raise EventDCError(f"no prediction for GT {gt_dir / missing[0]} ({len(missing)} missing in all)",
                           pred_dir / missing[0])
    extra = sorted(pred_files - set(gt_files))
    if extra:
        raise EventDCError(f"prediction has no GT counterpart {gt_dir / extra[0]} ({len(extra)} in all)",
                           pred_dir / extra[0])
    acc = MetricAccumulator(**accumulator_options)
    for rel in gt_files:
        pred, gt = read_depth(pred_dir / rel), read_depth(gt_dir / rel)
        if pred.shape != gt.shape:
            raise EventDCError(f"prediction is {pred.shape[1]}x{pred.shape[0]} but GT {gt_dir / rel} is "
                               f"{gt.shape[1]}x{gt.shape[0]}", pred_dir / rel)
        motion = None
        if motion_dir:
            motion_path = Path(motion_dir) / rel
            motion = read_mask(motion_path)
            if motion.shape != gt.shape:
                raise EventDCError(f"motion mask is {motion.shape[1]}x{motion.shape[0]}, GT is "
                                   f"{gt.shape[1]}x{gt.shape[0]}", motion_path)
        acc.add(pred, gt, motion)
    return acc.result()


def write_json(path: str | os.PathLike, results: dict) -> None:
    from eventdc.io import write_text

    write_text(path, json.dumps(results, indent=2) + "\n")
