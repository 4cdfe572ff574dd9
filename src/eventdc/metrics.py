"""Depth-completion metrics, one definition for the whole project.

Protocol (KITTI devkit): each metric is computed per image over its valid-GT pixels (gt > 0, inside
the optional [min_depth, max_depth] range), then averaged over images. Batch size and image order
therefore never change a result. Depths are in metres; predictions are clamped to at least ``eps``
(and into the evaluation range, when one is given) before every metric, so that a zero, negative or
NaN prediction cannot make the inverse and log metrics infinite. The devkit does not clamp; on
predictions >= ``eps`` (every real depth map) both agree (tests/test_metrics_devkit.py).

Units: RMSE/MAE in mm, iRMSE/iMAE in 1/km, REL and sqREL unitless, delta thresholds in percent,
SILog / log MAE / log RMSE in natural-log units (the devkit's, not x 100). Definitions: docs/metrics.md.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from eventdc.errors import EventDCError

METRIC_KEYS = ("rmse_mm", "mae_mm", "irmse_per_km", "imae_per_km", "rel", "sq_rel", "silog", "log_mae",
               "log_rmse", "delta_1_05", "delta_1_10", "delta_1_15", "delta_1_25")
# Fixed regions in output order; the depth bins follow. An image adds to the regions it has pixels in.
REGIONS = ("all", "dynamic", "static", "lidar_fov", "lidar_fov_dynamic")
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
    log_err = np.log(p) - np.log(g)
    ratio = np.maximum(p / g, g / p)
    out = {
        "rmse_mm": float(np.sqrt(np.mean(err ** 2)) * 1000.0),
        "mae_mm": float(np.mean(np.abs(err)) * 1000.0),
        "irmse_per_km": float(np.sqrt(np.mean(inv_err ** 2)) * 1000.0),
        "imae_per_km": float(np.mean(np.abs(inv_err)) * 1000.0),
        "rel": float(np.mean(np.abs(err) / g)),
        "sq_rel": float(np.mean((err / g) ** 2)),  # the devkit's: over gt², not Eigen's over gt
        # sqrt(mean(d²) - mean(d)²) as the devkit writes it; the std form cannot go negative by rounding
        "silog": float(np.std(log_err)),
        "log_mae": float(np.mean(np.abs(log_err))),
        "log_rmse": float(np.sqrt(np.mean(log_err ** 2))),
    }
    for d in DELTAS:
        out[f"delta_{d:.2f}".replace(".", "_")] = float(np.mean(ratio < d) * 100.0)
    return out


def check_depth_range(min_depth: float | None, max_depth: float | None) -> None:
    """Refuse a depth range that no pixel can be in (or that is not a range at all)."""
    for name, value in (("min", min_depth), ("max", max_depth)):
        if value is not None and not (math.isfinite(value) and value >= 0):
            raise EventDCError(f"empty selection: {name} depth {value} is not a number >= 0 (metres)")
    if max_depth is not None and max_depth <= 0:
        raise EventDCError(f"empty selection: max depth {max_depth} m leaves no valid GT (gt > 0)")
    if min_depth is not None and max_depth is not None and min_depth > max_depth:
        raise EventDCError(f"empty selection: min depth {min_depth} m is above max depth {max_depth} m")


def lidar_fov_mask(sparse: np.ndarray) -> np.ndarray | None:
    """The rows at and below the highest sparse point (smallest row index); ``None`` without any point.

    A KITTI-style crop: the band above the top LiDAR beam has no measurement for any method.
    """
    rows = np.flatnonzero((np.isfinite(sparse) & (sparse > 0)).any(axis=1))
    if rows.size == 0:
        return None
    mask = np.zeros(sparse.shape, dtype=bool)
    mask[rows[0]:] = True
    return mask


@dataclass
class MetricAccumulator:
    """Per-image metrics averaged over images, per region (``REGIONS``, then the depth bins).

    ``dynamic`` and ``static`` need a motion mask (non-zero = moving). ``lidar_fov`` needs the
    image's sparse depth (the valid GT at and below its highest sparse point), ``lidar_fov_dynamic``
    both. An image without a mask, without a sparse map, or whose sparse map has no point, does not
    count in the regions it lacks; ``num_images`` of each region says how many did.
    """

    min_depth: float | None = None
    max_depth: float | None = None
    depth_bins: tuple[tuple[float, float], ...] = DEFAULT_DEPTH_BINS
    eps: float = EPS
    _sums: dict[str, dict[str, float]] = field(default_factory=dict)
    _counts: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_depth_range(self.min_depth, self.max_depth)

    def _add(self, region: str, values: dict[str, float] | None) -> None:
        if values is None:
            return
        sums = self._sums.setdefault(region, dict.fromkeys(METRIC_KEYS, 0.0))
        for k in METRIC_KEYS:
            sums[k] += values[k]
        self._counts[region] = self._counts.get(region, 0) + 1

    def add(self, pred: np.ndarray, gt: np.ndarray, motion: np.ndarray | None = None,
            sparse: np.ndarray | None = None) -> dict:
        """Add one image (H x W metres; ``sparse`` in metres, 0 = no point); returns its per-region metrics."""
        pred, gt = np.squeeze(np.asarray(pred)), np.squeeze(np.asarray(gt))
        kw = dict(min_depth=self.min_depth, max_depth=self.max_depth, eps=self.eps)
        regions: dict[str, np.ndarray | None] = {"all": None}
        moving = fov = None
        if motion is not None:
            moving = np.squeeze(np.asarray(motion)) > 0
            if moving.shape != gt.shape:
                raise EventDCError(f"motion mask {moving.shape} and GT {gt.shape} differ in shape")
            regions["dynamic"], regions["static"] = moving, ~moving
        if sparse is not None:
            sparse = np.squeeze(np.asarray(sparse, dtype=np.float64))
            if sparse.shape != gt.shape:
                raise EventDCError(f"sparse depth {sparse.shape} and GT {gt.shape} differ in shape")
            fov = lidar_fov_mask(sparse)
        if fov is not None:
            regions["lidar_fov"] = fov
            if moving is not None:
                regions["lidar_fov_dynamic"] = fov & moving
        for lo, hi in self.depth_bins:
            regions[f"depth_{lo:g}_{hi:g}m"] = (gt >= lo) & (gt < hi)
        result = {}
        for name, mask in regions.items():
            values = image_metrics(pred, gt, mask, **kw)
            self._add(name, values)
            if values is not None:
                result[name] = values
        return result

    def add_batch(self, pred, gt, motion=None, sparse=None) -> None:
        """Add a batch (B x 1 x H x W or B x H x W, numpy or torch): each image counts once."""
        to_np = lambda a: None if a is None else (a.detach().cpu().numpy() if hasattr(a, "detach") else np.asarray(a))
        pred, gt, motion, sparse = to_np(pred), to_np(gt), to_np(motion), to_np(sparse)
        for b in range(len(pred)):
            self.add(pred[b], gt[b], None if motion is None else motion[b], None if sparse is None else sparse[b])

    def result(self) -> dict[str, dict[str, float]]:
        """``{region: {metric: mean over images, "num_images": n}}``, regions in ``REGIONS`` order."""
        order = {r: i for i, r in enumerate(REGIONS)}
        out = {}
        for region in sorted(self._sums, key=lambda r: order.get(r, len(order))):  # stable: bins keep theirs
            n = self._counts[region]
            out[region] = {k: v / n for k, v in self._sums[region].items()}
            out[region]["num_images"] = n
        return out

    def require_result(self, source: str | os.PathLike | None = None) -> dict[str, dict[str, float]]:
        """``result()``, refusing an empty selection (no image with a valid GT pixel) with an error."""
        if "all" not in self._counts:
            span = "" if self.min_depth is None and self.max_depth is None else \
                f" in [{self.min_depth or 0:g}, {self.max_depth if self.max_depth is not None else math.inf:g}] m"
            raise EventDCError(f"empty selection: no valid GT pixel (gt > 0{span}) in any image", source)
        return self.result()


# Column names and digits of every metric in the tables (JSON keeps full precision).
METRIC_NAMES = {"rmse_mm": "RMSE (mm)", "mae_mm": "MAE (mm)", "irmse_per_km": "iRMSE (1/km)",
                "imae_per_km": "iMAE (1/km)", "rel": "REL", "sq_rel": "sqREL", "silog": "SILog",
                "log_mae": "log MAE", "log_rmse": "log RMSE", "delta_1_05": "δ<1.05", "delta_1_10": "δ<1.10",
                "delta_1_15": "δ<1.15", "delta_1_25": "δ<1.25"}
METRIC_DIGITS = {"rmse_mm": 1, "mae_mm": 1, "rel": 4, "sq_rel": 4, "silog": 4, "log_mae": 4, "log_rmse": 4}
# markdown_table's two tables: the depth-completion metrics, then the devkit's log / squared ones.
TABLE_COLUMNS = (("rmse_mm", "mae_mm", "irmse_per_km", "imae_per_km", "rel",
                  "delta_1_05", "delta_1_10", "delta_1_15", "delta_1_25"),
                 ("sq_rel", "silog", "log_mae", "log_rmse"))


def _cell(values: dict, key: str) -> str:
    """One table cell; ``-`` for a metric the results lack (JSON written before it existed)."""
    return f"{values[key]:.{METRIC_DIGITS.get(key, 2)}f}" if key in values else "-"


def markdown_table(results: dict[str, dict[str, float]]) -> str:
    """Results as markdown: one row per region, in two tables (the second: sqREL and the log metrics)."""
    tables = []
    for columns in TABLE_COLUMNS:
        rows = ["| region | images | " + " | ".join(METRIC_NAMES[k] for k in columns) + " |",
                "|" + "---|" * (2 + len(columns))]
        for region, m in results.items():
            rows.append(f"| {region} | {m['num_images']} | " + " | ".join(_cell(m, k) for k in columns) + " |")
        tables.append("\n".join(rows))
    return "\n\n".join(tables)


def comparison_table(results: dict[str, dict[str, dict[str, float]]], regions: tuple[str, ...] = ("all", "dynamic"),
                     metrics: tuple[str, ...] = ("rmse_mm", "mae_mm", "irmse_per_km", "delta_1_25")) -> str:
    """Methods side by side (``{method: results}``): one row per method, ``metrics`` of each region."""
    columns = [(r, m) for r in regions for m in metrics]
    rows = ["| method | " + " | ".join(f"{r} {METRIC_NAMES[m]}" for r, m in columns) + " |",
            "|" + "---|" * (1 + len(columns))]
    for method, res in results.items():
        rows.append(f"| {method} | " + " | ".join(_cell(res.get(r, {}), m) for r, m in columns) + " |")
    return "\n".join(rows)


def _png_files(root: Path) -> list[Path]:
    return sorted(p.relative_to(root) for p in root.rglob("*.png") if not p.name.startswith("."))


def _paired(folder: Path, rel: Path, what: str, gt_dir: Path, gt_shape: tuple[int, ...], read) -> np.ndarray:
    """The ``what`` image at ``folder / rel``, checked to exist and to have the GT's size."""
    path = folder / rel
    if not path.is_file():
        raise EventDCError(f"no {what} for GT {gt_dir / rel}", path)
    image = read(path)
    if image.shape != gt_shape:
        raise EventDCError(f"{what} is {image.shape[1]}x{image.shape[0]} but GT {gt_dir / rel} is "
                           f"{gt_shape[1]}x{gt_shape[0]}", path)
    return image


def score_folders(pred_dir: str | os.PathLike, gt_dir: str | os.PathLike,
                  motion_dir: str | os.PathLike | None = None, sparse_dir: str | os.PathLike | None = None,
                  **accumulator_options) -> dict:
    """Score uint16 depth PNGs in ``pred_dir`` against ``gt_dir``, paired by relative path.

    ``motion_dir`` (masks) and ``sparse_dir`` (uint16 depth PNGs, for ``lidar_fov``) must hold a file
    for every GT file; files of theirs without a GT counterpart are ignored. An empty selection is an error.
    """
    from eventdc.io import read_depth, read_mask

    acc = MetricAccumulator(**accumulator_options)  # first: a bad depth range fails before any file is read
    pred_dir, gt_dir = Path(pred_dir), Path(gt_dir)
    for d in (pred_dir, gt_dir, *(Path(e) for e in (motion_dir, sparse_dir) if e)):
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
    for rel in gt_files:
        gt = read_depth(gt_dir / rel)
        pred = _paired(pred_dir, rel, "prediction", gt_dir, gt.shape, read_depth)
        motion = _paired(Path(motion_dir), rel, "motion mask", gt_dir, gt.shape, read_mask) if motion_dir else None
        sparse = _paired(Path(sparse_dir), rel, "sparse depth", gt_dir, gt.shape, read_depth) if sparse_dir else None
        acc.add(pred, gt, motion, sparse)
    return acc.require_result(gt_dir)


def write_json(path: str | os.PathLike, results: dict) -> None:
    from eventdc.io import write_text

    write_text(path, json.dumps(results, indent=2) + "\n")


# -- command ------------------------------------------------------------------------------------
def _cmd_metrics(args) -> int:
    from eventdc.io import check_output

    if args.json:
        check_output(args.json, "--json", suffixes=(".json",),
                     inputs={"--pred": args.pred, "--gt": args.gt, "--motion": args.motion, "--sparse": args.sparse})
    results = score_folders(args.pred, args.gt, args.motion, args.sparse, min_depth=args.min_depth,
                            max_depth=args.max_depth)
    print(markdown_table(results))
    if args.json:
        write_json(args.json, results)
        print(f"wrote {args.json}")
    return 0


def add_depth_range_arguments(p) -> None:
    """``--min-depth`` / ``--max-depth`` (m), shared by ``eventdc metrics`` and ``eventdc eval``."""
    from eventdc.checks import nonneg_float, positive_float

    p.add_argument("--min-depth", type=nonneg_float, help="score only GT at or beyond this depth, in metres")
    p.add_argument("--max-depth", type=positive_float, help="score only GT up to this depth, in metres (KITTI: 80)")


def add_parser(subparsers) -> None:
    m = subparsers.add_parser("metrics")
    m.add_argument("--pred", required=True, help="folder of uint16 depth PNGs (metres x 256)")
    m.add_argument("--gt", required=True, help="folder of uint16 GT PNGs, paired with --pred by relative path")
    m.add_argument("--motion", help="folder of motion masks (dynamic/static regions)")
    m.add_argument("--sparse", help="folder of uint16 sparse-depth PNGs (lidar_fov regions)")
    m.add_argument("--json", help="write the results here (.json)")
    add_depth_range_arguments(m)
    m.set_defaults(func=_cmd_metrics)
