"""``eventdc demo`` (``make demo``): the shipped models and the classical baselines on a fresh dynamic scene.

1. Render seeded dynamic scenes with the data engine (``eventdc.synth``, preset ``fullsyn-cpu``,
   256x128; the first ``--sequences`` sequences of ``--seed``, ``--frames`` frames each) into
   ``OUT/scene-*``. A rerun with the same options reuses them.
2. Run every shipped weights entry marked ``demo: true`` in the weights index (``eventdc pretrained
   list``; EventDC models first, then the learned RGB-D baselines) and the non-learned methods,
   each through ``eventdc eval``'s code path (``evaluate_method``), which also saves the predictions
   to ``OUT/predictions/SCENE/METHOD/{pred,gt,motion}``.
3. Print the metrics per method (overall and on moving objects; per image, averaged over every
   frame of every sequence) and, with several scenes, each scene's moving-object RMSE; write
   ``OUT/metrics.json`` (``{method: the eventdc metrics JSON of that method}``),
   ``OUT/metrics_per_scene.json`` (``{method: {sequence: its metrics JSON}}``) and ``OUT/panel.png``.
"""

from __future__ import annotations

import argparse
import multiprocessing
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from eventdc.errors import EventDCError

DEFAULT_SEED = 12  # its sequence 0: a street with several moving vehicles, on 8.5-12 % of each frame
DEFAULT_FRAMES = 6
# The first sequences of the seed, not picked ones: one 6-frame street ranked eventdc-tiny against its
# no-events twin on ~280 moving pixels of two frames; four streets cost the time of 24 frames (docs/pretrained.md).
DEFAULT_SEQUENCES = 4
PRESET = "fullsyn-cpu"
NON_LEARNED = ("ipbasic-extrapolate", "linear", "nearest")


def scene_folder(out: Path, seed: int, frames: int, size: tuple[int, int] | None = None, sequences: int = 1) -> Path:
    """The demo's dataset folder under ``out``. The name ends in a hash of the generator parameters, so a
    changed engine or preset renders anew instead of meeting a folder of other parameters."""
    import hashlib
    import json

    from eventdc.synth import make_config
    from eventdc.synth.dataset import generator_params

    cfg = make_config(PRESET, _size_overrides(size))
    params = json.dumps(generator_params(PRESET, cfg, seed, sequences, frames, val_sequences=0,
                                         test_sequences=sequences), sort_keys=True, default=str)
    tag = hashlib.sha256(params.encode()).hexdigest()[:8]
    return out / f"scene-seed{seed}-{sequences}x{frames}f-{cfg.width}x{cfg.height}-{tag}"


def _size_overrides(size: tuple[int, int] | None) -> list[str]:
    return [f"width={size[0]}", f"height={size[1]}"] if size else []


def render_scene(out: Path, seed: int, frames: int, size: tuple[int, int] | None = None,
                 progress: bool = True, sequences: int = 1) -> Path:
    """The demo's dataset folder (:func:`scene_folder`: sequences 0 .. ``sequences`` - 1 of ``seed``, all in
    the test split), generated unless already complete."""
    from eventdc.synth import generate_dataset

    root = scene_folder(out, seed, frames, size, sequences)
    generate_dataset(root, PRESET, _size_overrides(size), sequences=sequences, frames_per_seq=frames, seed=seed,
                     progress=progress, val_sequences=0, test_sequences=sequences)
    return root


def scene_rendered(root: Path, sequences: int) -> bool:
    """Whether every sequence of the demo's folder is complete (a rerun renders nothing)."""
    from eventdc.synth.dataset import sequence_complete, sequence_name

    return all(sequence_complete(root, sequence_name(s)) for s in range(sequences))


def compile_ahead(seed: int, frames: int, size: tuple[int, int] | None, weights_dir: str | Path | None,
                  use_ema: bool) -> None:
    """A child process's work beside the demo's first render: compile (and cache on disk) the numba kernels
    that the render does not use first, the LiDAR scan's and the event simulator's, then the methods' (one
    forward pass each on a synthetic batch of the demo's size). On a machine's first run this uses the
    second core while the render compiles its own; later runs only load the cache. Never fails the demo:
    any error here just leaves that compile to the demo itself."""
    import contextlib
    import os

    import torch

    with open(os.devnull, "w") as quiet, contextlib.redirect_stdout(quiet), contextlib.redirect_stderr(quiet):
        try:
            from eventdc.runtime.batch import predict, synthetic_batch
            from eventdc.synth import make_config
            from eventdc.synth.engine import SequenceEngine

            torch.set_num_threads(1)
            cfg = make_config(PRESET, _size_overrides(size))
            SequenceEngine(cfg, seed, 0, frames).compile_kernels()
            for method in demo_methods(weights_dir, use_ema)[0]:
                if any(p.numel() for p in method.model.parameters()):
                    batch = synthetic_batch(cfg.width, cfg.height, method.event_channels or 5)
                    with torch.no_grad():
                        predict(method.model, batch)
        except Exception:  # noqa: BLE001 - a warm-up only; the demo compiles whatever is left
            pass


def demo_methods(weights_dir: str | Path | None = None, use_ema: bool = True) -> tuple[list, list[str]]:
    """(methods, names of the shipped EventDC entries): the index's demo entries, then ``NON_LEARNED``."""
    from eventdc.pretrained import pretrained_path, read_index
    from eventdc.runtime.scoring import load_method

    entries = {n: e for n, e in read_index(weights_dir).items() if e.get("demo", True)}
    eventdc_first = sorted(entries, key=lambda n: (not entries[n]["model"].startswith("eventdc"), n))
    methods = []
    for name in eventdc_first:
        method = load_method(str(pretrained_path(name, weights_dir)), use_ema=use_ema)
        method.label = name
        methods.append(method)
    methods += [load_method(model=name) for name in NON_LEARNED]
    return methods, [n for n in eventdc_first if entries[n]["model"].startswith("eventdc")]


def per_scene_results(pred_root: Path, labels: list[str]) -> dict[str, dict[str, dict]]:
    """``{method: {sequence: metrics}}``, re-scored from the saved predictions (``eventdc metrics`` on
    each sequence's folders), so that a reader sees whether one scene carries the averaged table."""
    from eventdc.metrics import score_folders

    scenes = sorted(p.name for p in (pred_root / labels[0] / "gt").iterdir() if p.is_dir())
    kinds = ("pred", "gt", "motion", "sparse")
    return {label: {scene: score_folders(*(pred_root / label / kind / scene for kind in kinds)) for scene in scenes}
            for label in labels}


def scene_table(per_scene: dict[str, dict[str, dict]], region: str = "dynamic") -> str:
    """One row per method, one column per scene: ``region``'s RMSE (mm); ``-`` where a scene has none."""
    scenes = list(next(iter(per_scene.values())))
    rows = ["| method | " + " | ".join(f"{s} {region} RMSE (mm)" for s in scenes) + " |",
            "|" + "---|" * (1 + len(scenes))]
    for method, by_scene in per_scene.items():
        cells = [f"{by_scene[s][region]['rmse_mm']:.1f}" if region in by_scene[s] else "-" for s in scenes]
        rows.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def most_dynamic_index(dataset) -> int:
    """The sample whose valid ground truth is most covered by moving objects."""
    shares = []
    for i in range(len(dataset)):
        raw = dataset.raw(i)
        valid = raw["gt"] > 0
        moving = np.zeros_like(valid) if raw.get("motion") is None else np.asarray(raw["motion"]) > 0
        shares.append(float((moving & valid).sum()) / max(1, int(valid.sum())))
    return int(np.argmax(shares))


def zoom_box(moving: np.ndarray, aspect: float, margin: float = 0.3, min_frac: float = 0.3) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1) around the largest moving object, of the tile's aspect ratio, inside the image."""
    H, W = moving.shape
    count, labels, stats, _ = cv2.connectedComponentsWithStats(moving.astype(np.uint8), connectivity=8)
    if count <= 1:
        return 0, 0, W, H
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    x, y, w, h = (int(stats[k, c]) for c in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP, cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT))
    bw = max(w * (1 + 2 * margin), h * (1 + 2 * margin) * aspect, min_frac * W)
    bw = min(bw, W, H * aspect)
    bh = bw / aspect
    cx, cy = x + w / 2, y + h / 2
    x0 = int(round(min(max(cx - bw / 2, 0), W - bw)))
    y0 = int(round(min(max(cy - bh / 2, 0), H - bh)))
    return x0, y0, x0 + int(round(bw)), y0 + int(round(bh))


def _zoom(tile: np.ndarray, box: tuple[int, int, int, int]) -> np.ndarray:
    x0, y0, x1, y1 = box
    return cv2.resize(tile[y0:y1, x0:x1], (tile.shape[1], tile.shape[0]), interpolation=cv2.INTER_NEAREST)


def demo_panel(raw: dict, predictions: dict[str, np.ndarray]) -> np.ndarray:
    """Row 1: RGB (zoom box drawn) | events | sparse | GT. One row per method: prediction | |error| | both zoomed
    on the largest moving object."""
    from eventdc.viz import colorize_depth, colorize_sparse, compose_panel, error_map, event_frame_image

    gt = raw["gt"]
    H, W = gt.shape
    moving = np.zeros((H, W), bool) if raw.get("motion") is None else np.asarray(raw["motion"]) > 0
    box = zoom_box(moving, W / H)
    rgb = np.ascontiguousarray(raw["rgb"], dtype=np.uint8).copy()
    cv2.rectangle(rgb, box[:2], (box[2] - 1, box[3] - 1), (255, 255, 0), 1)
    tiles = [("RGB (box: zoom)", rgb), ("events", event_frame_image(raw["events"], H, W)),
             ("sparse LiDAR", colorize_sparse(raw["sparse"])), ("GT", colorize_depth(gt))]
    for label, pred in predictions.items():
        depth, error = colorize_depth(pred), error_map(pred, gt)
        tiles += [(label, depth), (f"{label} |error| 0-2 m", error), (f"{label} (zoom)", _zoom(depth, box)),
                  (f"{label} |error| (zoom)", _zoom(error, box))]
    return compose_panel(tiles, columns=4)


def run_demo(out: str | Path = "demo_out", seed: int = DEFAULT_SEED, frames: int = DEFAULT_FRAMES,
             size: tuple[int, int] | None = None, weights_dir: str | Path | None = None, use_ema: bool = True,
             progress: bool = True, sequences: int = DEFAULT_SEQUENCES) -> dict[str, dict]:
    """Render, complete, score and draw; returns ``{method: eventdc metrics results}``."""
    from eventdc.datasets.layout import frame_name
    from eventdc.io import read_depth
    from eventdc.metrics import comparison_table, write_json
    from eventdc.pretrained import weights_folder
    from eventdc.runtime.data import build_eval_dataset
    from eventdc.runtime.scoring import evaluate_method
    from eventdc.viz import write_panel

    out = Path(out)
    if frames < 1 or sequences < 1:
        raise EventDCError(f"--frames and --sequences must be >= 1, got {frames} and {sequences}")
    scenes = "a dynamic scene" if sequences == 1 else f"{sequences} dynamic scenes (sequences 0-{sequences - 1})"
    print(f"[1/3] rendering {scenes} ({PRESET}, seed {seed}, {frames} frames each) into {out}")
    # Numba caches compiled kernels on disk, so only a machine's first run waits for them.
    print("      (on a machine's first run, the data engine's and the models' numba kernels compile first: "
          "about 30 s on 2 cores)")
    helper = None
    if not scene_rendered(scene_folder(out, seed, frames, size, sequences), sequences):  # else nothing to overlap
        helper = multiprocessing.get_context("spawn").Process(target=compile_ahead, daemon=True,
                                                              args=(seed, frames, size, weights_dir, use_ema))
        helper.start()
    try:
        root = render_scene(out, seed, frames, size, progress, sequences)
        methods, eventdc_names = demo_methods(weights_dir, use_ema)
        if helper is not None:
            # Waiting for its last compiles beats compiling them twice; a stuck helper is not waited for long.
            helper.join(timeout=30)
    finally:  # and after an error, not at all
        if helper is not None and helper.is_alive():
            helper.terminate()
    if eventdc_names:
        print(f"      shipped EventDC weights: {', '.join(eventdc_names)}")
    else:
        print(f"      no shipped EventDC weights found in {weights_folder(weights_dir)}: running the other "
              f"methods only (see docs/pretrained.md)")
    print(f"[2/3] completing depth with {len(methods)} methods: {', '.join(m.label for m in methods)}")
    pred_root = out / "predictions" / root.name  # per scene: a rerun overwrites exactly its own files
    results = {}
    for method in tqdm(methods, desc="demo", unit=" method", disable=not progress):
        results[method.label] = evaluate_method(method, root, "test", save_dir=pred_root / method.label,
                                                progress=False)
    print(f"[3/3] metrics per image, averaged over {sequences * frames} images (RMSE/MAE in mm; 'dynamic' = pixels "
          f"on moving objects)")
    print(comparison_table(results))
    # The benchmark judges where a LiDAR can see (docs/benchmark.md); above its top row every method extrapolates.
    print("where the LiDAR sees (the benchmark's regions: lidar_fov, and its moving objects lidar_fov_dynamic):")
    print(comparison_table(results, regions=("lidar_fov", "lidar_fov_dynamic"), metrics=("rmse_mm", "mae_mm")))
    write_json(out / "metrics.json", results)
    per_scene = per_scene_results(pred_root, [m.label for m in methods])
    write_json(out / "metrics_per_scene.json", per_scene)
    if sequences > 1:
        print("per scene, on moving objects:")
        print(scene_table(per_scene))
    dataset = build_eval_dataset(str(root), "test")
    raw = dataset.raw(most_dynamic_index(dataset))
    name = f"{raw['sequence']}/{frame_name(raw['index'])}.png"
    predictions = {m.label: read_depth(pred_root / m.label / "pred" / name) for m in methods}
    write_panel(out / "panel.png", demo_panel(raw, predictions))
    print(f"wrote {out / 'metrics.json'}, {out / 'metrics_per_scene.json'} and {out / 'panel.png'} (frame {name}); "
          f"predictions in {pred_root}")
    return results


def _cmd_demo(args) -> int:
    from eventdc.io import check_output

    check_output(args.out, "--out", folder=True, inputs={"--weights-dir": args.weights_dir}, force=args.force)
    run_demo(args.out, args.seed, args.frames, args.size, args.weights_dir, use_ema=not args.no_ema,
             progress=not args.no_progress, sequences=args.sequences)
    return 0


def add_parser(subparsers) -> None:
    from eventdc.checks import nonneg_int, positive_int, size_wxh

    p = subparsers.add_parser("demo", formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--out", default="demo_out", help="output folder (a rerun with the same options reuses "
                                                     "its rendered scene)")
    p.add_argument("--seed", type=nonneg_int, default=DEFAULT_SEED, help="scene seed of the data engine")
    p.add_argument("--frames", type=positive_int, default=DEFAULT_FRAMES, help="frames per scene")
    p.add_argument("--sequences", type=positive_int, default=DEFAULT_SEQUENCES,
                   help="scenes: the seed's first SEQUENCES sequences")
    p.add_argument("--size", type=size_wxh, help=f"WIDTHxHEIGHT in pixels (default: the {PRESET} preset's 256x128)")
    p.add_argument("--weights-dir", help="weights folder (default: $EVENTDC_WEIGHTS_DIR, else the package's)")
    p.add_argument("--no-ema", action="store_true", help="raw weights even where EMA weights exist")
    p.add_argument("--force", action="store_true", help="write into --out even if it is an eventdc dataset")
    p.add_argument("--no-progress", action="store_true", help="no progress bars (the step lines are still printed)")
    p.set_defaults(func=_cmd_demo)
