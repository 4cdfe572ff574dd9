"""The robustness benchmark (issue 10): trained EventDC against an RGB-D baseline under sensor trouble.

Every sweep point is a small dataset that the data engine (``eventdc.synth``) renders with one knob
changed: the event noise rate and the contrast-threshold mismatch, the LiDAR-camera latency, the
extrinsic miscalibration (rotation, translation), the exposure and the radial blur, low light, a
static scene with a static camera, and low texture. The same scenes (seed 7, disjoint from the
training data of seed 0) are rendered at every point of a sweep, so the rows differ only by the knob.
Each model is scored by ``eventdc.evaluate`` (the code path of ``eventdc eval``).

    .venv/bin/python benchmarks/robustness.py --checkpoint eventdc-tiny --checkpoint runs/s2d/best.pt \\
        --label eventdc-tiny --label s2d-cpu --method ipbasic-extrapolate

Writes into ``--out`` (default outputs/robustness): ``robustness.md`` and ``robustness.json`` (a
table per sweep: RMSE/MAE overall and on moving objects per model, and the first model minus each
other one), ``plots/SWEEP.png`` (RMSE against the knob, one line per model), ``gallery/*.png`` (the
points where the first model is worst against the second: its worst sample there), and the cache
``data/`` (generated points) and ``eval/`` (per model and point: metrics and predictions). A killed
run resumes: finished points and evaluations are skipped. Docs: docs/robustness.md.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import multiprocessing
import os
import re
import shlex
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from eventdc.errors import EventDCError
from eventdc.runtime.device import cpu_name

DEFAULT_OUT = Path("outputs/robustness")
SEED = 7  # training data uses seed 0: other scenes
# Every point, unless --base overrides it. No zoom blur (engine v2's presets draw one per sample), so
# that each sweep changes one thing; the zoom-blur sweep sets a fixed strength.
BASE = ("lighting=day", "ego_mode=driving", "radial_blur_strength=0")
# A static scene and camera from existing keys: nothing moves (pedestrians and cyclists always walk / ride).
STATIC = {"ego_speed_max_mps": 0.0, "handheld_shake_deg": 0.0, "object_speed_max_mps": 0.0,
          "pedestrians_per_100m": 0.0, "cyclists_per_100m": 0.0}


@dataclass(frozen=True)
class Point:
    value: float  # position on the x axis
    text: str  # row / tick label
    overrides: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Sweep:
    name: str
    title: str
    axis: str  # x-axis label and first column header
    points: tuple[Point, ...]
    categorical: bool = False  # ticks at the points' texts instead of round numbers


def _numeric(key: str, values: list[float], unit_scale: float = 1.0, fmt: str = "{:g}") -> tuple[Point, ...]:
    """Points setting ``key`` to ``value * unit_scale`` (the table shows ``value``)."""
    out = []
    for v in values:
        raw = v * unit_scale
        out.append(Point(v, fmt.format(v), {key: int(round(raw)) if key.endswith("_us") else raw}))
    return tuple(out)


SWEEPS: tuple[Sweep, ...] = (
    Sweep("event_noise", "Event noise rate", "noise events per pixel (Hz)",
          _numeric("event_shot_noise_hz", [0.0, 1.0, 3.0, 10.0])),
    Sweep("threshold_mismatch", "Contrast-threshold mismatch", "per-pixel threshold std (log units)",
          _numeric("event_threshold_sigma", [0.0, 0.03, 0.06, 0.12])),
    Sweep("latency", "LiDAR-camera latency", "latency (ms)", _numeric("lidar_latency_us", [0.0, 10.0, 30.0, 60.0], 1000)),
    Sweep("calibration_rotation", "Extrinsic rotation error", "rotation error (deg)",
          _numeric("lidar_calib_rot_deg", [0.0, 0.5, 1.0, 2.0])),
    Sweep("calibration_translation", "Extrinsic translation error", "translation error (cm)",
          _numeric("lidar_calib_trans_m", [0.0, 5.0, 10.0, 20.0], 0.01)),
    Sweep("exposure", "Motion blur: exposure time", "exposure (ms)", _numeric("exposure_us", [2.0, 8.0, 16.0, 32.0], 1000)),
    Sweep("radial_blur", "Radial zoom blur", "radial blur strength", tuple(
        Point(v, f"{v:g}", {"radial_blur_strength": v, "radial_blur_min": v, "radial_blur_ref_speed_mps": 0.0})
        for v in (0.0, 0.02, 0.05, 0.1))),  # a fixed strength: no draw, no speed scaling
    Sweep("lighting", "Low light", "lighting", (
        Point(0, "day"), Point(1, "dusk", {"lighting": "dusk"}), Point(2, "night", {"lighting": "night"}),
        Point(3, "night, 8 ms", {"lighting": "night", "exposure_us": 8000})), categorical=True),
    Sweep("static", "Static scene, static camera (few events)", "motion", (
        Point(0, "all moving"), Point(1, "static camera", {"ego_speed_max_mps": 0.0, "handheld_shake_deg": 0.0}),
        Point(2, "all static", dict(STATIC))), categorical=True),
    Sweep("texture", "Low texture", "texture contrast", _numeric("texture_contrast", [1.0, 0.5, 0.25, 0.0])),
)
SWEEP_NAMES = tuple(s.name for s in SWEEPS)


# -- sweep points as datasets ---------------------------------------------------------------------
def _as_dict(overrides: list[str] | tuple[str, ...]) -> dict[str, str]:
    from eventdc.synth.config import _split

    return dict(_split(o) for o in overrides)


def _effective(cfg, key: str):
    """The value ``key`` has in effect (the defaults that mean "the preset's / the lighting's" resolved)."""
    from eventdc.events.simulator import PRESETS as EVENT_PRESETS
    from eventdc.synth.sensors import exposure_us

    if key == "exposure_us" and cfg.lighting != "mixed":
        return exposure_us(cfg, cfg.lighting)
    if key == "event_shot_noise_hz" and cfg.event_shot_noise_hz < 0:
        return EVENT_PRESETS[cfg.event_preset].shot_noise_hz
    if key == "event_threshold_sigma" and cfg.event_threshold_sigma < 0:
        return EVENT_PRESETS[cfg.event_preset].sigma
    return getattr(cfg, key)


def point_overrides(preset: str, base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """``overrides`` without the entries that change nothing (e.g. ``exposure_us=8000`` by day, the
    preset's own noise rate), so that equal points share one dataset."""
    from eventdc.synth.config import make_config

    kept = dict(overrides)
    for key, value in overrides.items():
        others = {**base, **{k: v for k, v in kept.items() if k != key}}
        if _effective(make_config(preset, others), key) == _effective(make_config(preset, {**others, key: value}), key):
            del kept[key]
    return kept


@dataclass(frozen=True)
class Plan:
    """Where and how sweep points are generated."""

    out: Path
    preset: str
    base: dict[str, Any]
    seed: int
    sequences: int
    frames: int
    first_sequence: int

    def point_id(self, overrides: dict[str, Any]) -> str:
        from eventdc.synth.config import make_config
        from eventdc.synth.dataset import generator_params

        cfg = make_config(self.preset, {**self.base, **overrides})
        params = generator_params(self.preset, cfg, self.seed, self.sequences, self.frames, self.first_sequence,
                                  0, self.sequences)
        digest = hashlib.sha1(json.dumps(params, sort_keys=True, default=str).encode()).hexdigest()[:10]
        slug = "_".join(f"{k}={v}" for k, v in sorted(overrides.items())) or "base"
        return re.sub(r"[^A-Za-z0-9_.=-]", "-", slug)[:48] + "-" + digest  # the digest keeps cut names apart

    def data_dir(self, overrides: dict[str, Any]) -> Path:
        return self.out / "data" / self.point_id(overrides)

    def generate(self, overrides: dict[str, Any]) -> Path:
        """Generate (or resume) one point: every sequence goes to the ``test`` split."""
        from eventdc.synth.dataset import generate_dataset

        root = self.data_dir(overrides)
        generate_dataset(root, self.preset, [f"{k}={v}" for k, v in {**self.base, **overrides}.items()],
                         sequences=self.sequences, frames_per_seq=self.frames, seed=self.seed, workers=1,
                         progress=False, first_sequence=self.first_sequence, val_sequences=0,
                         test_sequences=self.sequences)
        return root

    def is_generated(self, overrides: dict[str, Any]) -> bool:
        return (self.data_dir(overrides) / "meta.yaml").is_file()


def _generate_task(args: tuple[Plan, dict]) -> str:
    plan, overrides = args
    return str(plan.generate(overrides))


@contextmanager
def _single_threaded_children() -> Iterator[None]:
    """Spawned generator processes inherit one numba thread each (several processes share the cores)."""
    old = os.environ.get("NUMBA_NUM_THREADS")
    os.environ["NUMBA_NUM_THREADS"] = "1"
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("NUMBA_NUM_THREADS", None)
        else:
            os.environ["NUMBA_NUM_THREADS"] = old


def generate_points(plan: Plan, points: list[dict], workers: int, progress: bool) -> None:
    """Every point not yet generated, ``workers`` points at a time."""
    from tqdm import tqdm

    todo = [p for p in points if not plan.is_generated(p)]
    bar = tqdm(total=len(todo), desc="robustness: generate", unit=" point", disable=not progress or not todo)
    try:
        if workers <= 1 or len(todo) <= 1:
            for p in todo:
                plan.generate(p)
                bar.update(1)
            return
        with _single_threaded_children():
            pool = multiprocessing.get_context("spawn").Pool(min(workers, len(todo)))
        try:
            for _ in pool.imap_unordered(_generate_task, [(plan, p) for p in todo]):
                bar.update(1)
            pool.close()
        except BaseException:
            pool.terminate()
            raise
        finally:
            pool.join()
    finally:
        bar.close()


def events_per_sample(root: Path) -> float:
    """Mean events per sample of a generated point (its sample windows do not overlap)."""
    from eventdc.datasets.layout import EventDCLayout

    layout = EventDCLayout(root)
    samples = layout.split("test")
    total = 0
    for seq in sorted({s.sequence for s in samples}):
        with layout.events_file(seq) as f:
            total += len(f)
    return total / max(len(samples), 1)


# -- models ---------------------------------------------------------------------------------------
@dataclass
class Model:
    label: str
    key: str  # cache folder name: changes with the weights
    checkpoint: str | None = None
    method: str | None = None


def _file_digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()[:10]


def resolve_models(checkpoints: list[str], labels: list[str], methods: list[str], use_ema: bool) -> list[Model]:
    """Checkpoints (files or pretrained names) with their labels, then non-learned methods by name."""
    from eventdc.checkpoint import load_checkpoint
    from eventdc.pretrained import resolve_checkpoint
    from eventdc.models import list_models

    if len(labels) > len(checkpoints):
        raise EventDCError(f"{len(labels)} --label for {len(checkpoints)} --checkpoint (one label per checkpoint)")
    models = []
    for i, ref in enumerate(checkpoints):
        path = resolve_checkpoint(ref)
        label = labels[i] if i < len(labels) else load_checkpoint(path)["model_spec"]["name"]
        key = f"{label}-{_file_digest(path)}" + ("" if use_ema else "-raw")
        models.append(Model(label, re.sub(r"[^A-Za-z0-9_.=-]", "-", key), checkpoint=str(path)))
    known = list_models()
    for name in methods:
        if name not in known:
            raise EventDCError(f"unknown method {name!r} (non-learned ones: see `eventdc models`)")
        models.append(Model(name, name, method=name))
    seen = [m.label for m in models]
    if len(set(seen)) != len(seen):
        raise EventDCError(f"two models share a label ({', '.join(seen)}): give --label for each checkpoint")
    if len(models) < 1:
        raise EventDCError("give at least one --checkpoint or --method")
    return models


def evaluate_point(loaded, root: Path, cache: Path, device) -> dict:
    """Metrics of a loaded method on one generated point, cached with its predictions (``cache/pred``)."""
    from eventdc.runtime.scoring import evaluate_method
    from eventdc.metrics import write_json

    done = cache / "metrics.json"
    if done.is_file():
        return json.loads(done.read_text())
    results = evaluate_method(loaded, root, "test", device=device, save_dir=cache, progress=False)
    write_json(done, results)  # last: a killed evaluation is redone
    return results


def per_sample_rmse(cache: Path) -> dict[str, float]:
    """RMSE (mm) per sample key ``SEQUENCE/NNNNNN`` from an evaluation's saved predictions."""
    from eventdc.io import read_depth
    from eventdc.metrics import image_metrics

    out = {}
    for gt_file in sorted((cache / "gt").rglob("*.png")):
        rel = gt_file.relative_to(cache / "gt")
        m = image_metrics(read_depth(cache / "pred" / rel), read_depth(gt_file))
        if m is not None:
            out[str(rel.with_suffix(""))] = m["rmse_mm"]
    return out


# -- report ---------------------------------------------------------------------------------------
def _metric(results: dict, region: str, key: str = "rmse_mm") -> float:
    return float(results[region][key]) if region in results else math.nan


def _cell(value: float, signed: bool = False) -> str:
    if not math.isfinite(value):
        return "–"
    return f"{value:+.1f}" if signed else f"{value:.1f}"


def sweep_table(sweep: Sweep, rows: list[dict], labels: list[str]) -> str:
    """Markdown: one row per point; per model RMSE and MAE (all, dynamic); the first model minus the others."""
    ref = labels[0]
    head = [sweep.axis, "events / sample"]
    for lab in labels:
        head += [f"{lab} RMSE", f"{lab} RMSE dyn", f"{lab} MAE", f"{lab} MAE dyn"]
    for other in labels[1:]:
        head += [f"{ref} − {other} RMSE", f"{ref} − {other} RMSE dyn"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in rows:
        res = row["results"]
        cells = [row["text"], f"{row['events_per_sample']:,.0f}"]
        for lab in labels:
            cells += [_cell(_metric(res[lab], "all")), _cell(_metric(res[lab], "dynamic")),
                      _cell(_metric(res[lab], "all", "mae_mm")), _cell(_metric(res[lab], "dynamic", "mae_mm"))]
        for other in labels[1:]:
            for region in ("all", "dynamic"):
                cells.append(_cell(_metric(res[ref], region) - _metric(res[other], region), signed=True))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def summary_table(report: dict) -> str:
    """Markdown: every point of every sweep in one table, RMSE overall and on moving objects per model."""
    labels = [m["label"] for m in report["models"]]
    head = ["sweep", "point", "events / sample"] + [f"{lab} {region}" for lab in labels for region in ("all", "dyn")]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for sweep in report["sweeps"].values():
        for row in sweep["rows"]:
            cells = [sweep["title"], row["text"], f"{row['events_per_sample']:,.0f}"]
            cells += [_cell(_metric(row["results"][lab], region)) for lab in labels for region in ("all", "dynamic")]
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def sweep_plot(sweep: Sweep, rows: list[dict], labels: list[str]) -> np.ndarray:
    from eventdc.viz import Series, line_plot

    xs = [r["value"] for r in rows]
    series = []
    for k, lab in enumerate(labels):  # one colour per model; dashed: moving objects only
        series.append(Series(lab, xs, [_metric(r["results"][lab], "all") for r in rows], colour=k))
        dyn = [_metric(r["results"][lab], "dynamic") for r in rows]
        if any(math.isfinite(v) for v in dyn):
            series.append(Series(f"{lab} (dynamic)", xs, dyn, colour=k, dashed=True))
    ticks = [(r["value"], r["text"]) for r in rows] if sweep.categorical else None
    return line_plot(series, title=sweep.title, x_label=sweep.axis, y_label="RMSE (mm)", x_ticks=ticks)


def gallery(report: dict, plan: Plan, models: list[Model], limit: int) -> list[dict]:
    """Panels for the points where the first model is worse than the second (else its relatively worst
    points): the sample there with the largest RMSE difference."""
    from eventdc.datasets.layout import EventDCLayout, SampleRef
    from eventdc.io import read_depth
    from eventdc.viz import colorize_depth, colorize_sparse, compose_panel, error_map, event_frame_image, write_panel

    for old in (plan.out / "gallery").glob("*.png"):  # panels of an earlier run would be taken for this one's
        old.unlink()
    if len(models) < 2 or limit <= 0:
        return []
    a, b = models[0], models[1]
    points = {}
    for sweep in report["sweeps"].values():
        for row in sweep["rows"]:
            diff = _metric(row["results"][a.label], "all") - _metric(row["results"][b.label], "all")
            points.setdefault(row["point"], (diff, row, sweep["title"]))
    ranked = sorted(points.values(), key=lambda t: -t[0])
    worse = [t for t in ranked if t[0] > 0]
    cases = []
    for diff, row, title in (worse or ranked)[:limit]:
        root = plan.out / "data" / row["point"]
        ca, cb = plan.out / "eval" / a.key / row["point"], plan.out / "eval" / b.key / row["point"]
        ra, rb = per_sample_rmse(ca), per_sample_rmse(cb)
        key = max(ra, key=lambda k: ra[k] - rb.get(k, math.inf))
        seq, idx = key.split("/")
        layout = EventDCLayout(root)
        raw = layout.read_sample(SampleRef(seq, int(idx)))
        pa, pb = read_depth(ca / "pred" / f"{key}.png"), read_depth(cb / "pred" / f"{key}.png")
        gt = raw["gt"]
        H, W = gt.shape
        panel = compose_panel([
            ("RGB", raw["rgb"]), (f"events ({len(raw['events'])})", event_frame_image(raw["events"], H, W)),
            ("sparse", colorize_sparse(raw["sparse"])), ("GT", colorize_depth(gt)),
            (f"{a.label} {ra[key]:.0f} mm", colorize_depth(pa)), (f"{b.label} {rb[key]:.0f} mm", colorize_depth(pb)),
            (f"{a.label} |error| 0-2 m", error_map(pa, gt)), (f"{b.label} |error| 0-2 m", error_map(pb, gt)),
        ], columns=4)
        name = f"{row['point']}.png"
        write_panel(plan.out / "gallery" / name, panel)
        cases.append({"sweep": title, "point": row["text"], "file": f"gallery/{name}", "sample": key,
                      "point_rmse_diff_mm": diff, "rmse_mm": {a.label: ra[key], b.label: rb[key]},
                      "events": len(raw["events"]), "dynamic_fraction": float((raw["motion"] > 0).mean())
                      if raw["motion"] is not None else None})
    return cases


def header(argv: list[str]) -> dict:
    import torch

    from eventdc.checkpoint import git_hash

    gpu = torch.cuda.get_device_name(0) if torch.cuda.is_available() else "no GPU"
    python = Path(sys.executable)
    if python.is_relative_to(Path.cwd()):  # e.g. .venv/bin/python, as the user typed it
        python = python.relative_to(Path.cwd())
    else:
        python = Path("python")
    return {"command": f"{python} benchmarks/robustness.py " + " ".join(shlex.quote(a) for a in argv),
            "machine": f"{cpu_name()}, {gpu} (torch {torch.__version__}, "
                       f"torch threads: {torch.get_num_threads()})",
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "git": git_hash()}


def render_markdown(report: dict) -> str:
    h = report["header"]
    out = ["# Robustness benchmark", "",
           f"Command: `{h['command']}`  ", f"Machine: {h['machine']}  ", f"Date: {h['date']}, git {h['git']}  ",
           f"Data: preset `{report['data']['preset']}`, seed {report['data']['seed']}, sequences "
           f"{report['data']['first_sequence']}..{report['data']['first_sequence'] + report['data']['sequences'] - 1} "
           f"× {report['data']['frames']} frames per point, base `{' '.join(report['data']['base'])}`", "",
           "RMSE / MAE in mm over all valid GT pixels and over moving objects (dyn; – where nothing moves); "
           f"the last columns are {report['models'][0]['label']} minus each other model (negative: "
           f"{report['models'][0]['label']} is better).", "",
           "## Summary (RMSE, mm)", "", summary_table(report), ""]
    for sweep in report["sweeps"].values():
        out += [f"## {sweep['title']}", "", sweep["table"], "", f"![{sweep['title']}]({sweep['plot']})", ""]
    cases = report.get("gallery") or []
    if cases:
        a, b = report["models"][0]["label"], report["models"][1]["label"]
        out += ["## Failure cases", "",
                f"Points where {a} is furthest behind {b} (RMSE difference of the point), each with the sample "
                "of the largest difference.", "",
                f"| sweep | point | Δ RMSE point (mm) | sample | {a} (mm) | {b} (mm) | events | moving pixels | panel |",
                "|---|---|---|---|---|---|---|---|---|"]
        for c in cases:
            dyn = "–" if c["dynamic_fraction"] is None else f"{100 * c['dynamic_fraction']:.1f} %"
            out.append(f"| {c['sweep']} | {c['point']} | {c['point_rmse_diff_mm']:+.1f} | {c['sample']} | "
                       f"{c['rmse_mm'][a]:.1f} | {c['rmse_mm'][b]:.1f} | {c['events']:,} | {dyn} | "
                       f"[png]({c['file']}) |")
        out.append("")
    return "\n".join(out)


# -- main -----------------------------------------------------------------------------------------
def select_sweeps(names: str | None, quick: bool) -> list[Sweep]:
    chosen = list(SWEEPS)
    if names:
        wanted = [n.strip() for n in names.split(",") if n.strip()]
        unknown = [n for n in wanted if n not in SWEEP_NAMES]
        if unknown:
            raise EventDCError(f"unknown sweep {', '.join(unknown)} (choose from {', '.join(SWEEP_NAMES)})")
        chosen = [s for s in SWEEPS if s.name in wanted]
    if quick:  # the two ends of each sweep
        chosen = [Sweep(s.name, s.title, s.axis, (s.points[0], s.points[-1]), s.categorical) for s in chosen]
    return chosen


def run(args, argv: list[str]) -> dict:
    from eventdc.runtime.scoring import load_method
    from eventdc.io import write_text
    from eventdc.metrics import write_json
    from eventdc.synth.config import make_config
    from eventdc.runtime.device import resolve_device, set_threads
    from eventdc.viz import write_panel

    # torch and numba together: they share the OpenMP pool, so numba's count would also become torch's.
    set_threads(args.threads)
    sequences, frames = (1, 2) if args.quick else (args.sequences, args.frames)
    if sequences < 1 or frames < 1:
        raise EventDCError(f"--sequences and --frames must be >= 1, got {sequences} and {frames}")
    base = {**_as_dict(BASE), **_as_dict(args.base or [])}
    make_config(args.preset, base)  # a bad --base fails here, before anything is written
    plan = Plan(Path(args.out), args.preset, base, args.seed, sequences, frames, args.first_sequence)
    sweeps = select_sweeps(args.sweeps, args.quick)
    models = resolve_models(args.checkpoint or [], args.label or [], args.method or [], not args.no_ema)
    points = {s.name: [point_overrides(args.preset, base, p.overrides) for p in s.points] for s in sweeps}
    unique = list({plan.point_id(o): o for ps in points.values() for o in ps}.values())
    print(f"{len(sweeps)} sweeps, {len(unique)} distinct points × {sequences * frames} samples, "
          f"{len(models)} models -> {plan.out}", flush=True)
    generate_points(plan, unique, args.workers, not args.no_progress)

    from tqdm import tqdm

    device = resolve_device(args.device)
    results: dict[str, dict[str, dict]] = {}
    for m in models:
        loaded = load_method(m.checkpoint, m.method, use_ema=not args.no_ema)
        for o in tqdm(unique, desc=f"robustness: eval {m.label}", unit=" point", disable=args.no_progress):
            pid = plan.point_id(o)
            results.setdefault(pid, {})[m.label] = evaluate_point(loaded, plan.data_dir(o),
                                                                  plan.out / "eval" / m.key / pid, device)
    labels = [m.label for m in models]
    report = {"header": header(argv), "models": [m.__dict__ for m in models],
              "data": {"preset": args.preset, "seed": args.seed, "sequences": sequences, "frames": frames,
                       "first_sequence": args.first_sequence, "base": [f"{k}={v}" for k, v in base.items()]},
              "sweeps": {}}
    for sweep, pts in ((s, points[s.name]) for s in sweeps):
        rows = []
        for p, o in zip(sweep.points, pts):
            pid = plan.point_id(o)
            rows.append({"value": p.value, "text": p.text, "overrides": o, "point": pid,
                         "events_per_sample": events_per_sample(plan.data_dir(o)), "results": results[pid]})
        plot = f"plots/{sweep.name}.png"
        write_panel(plan.out / plot, sweep_plot(sweep, rows, labels))
        report["sweeps"][sweep.name] = {"title": sweep.title, "axis": sweep.axis, "rows": rows, "plot": plot,
                                        "table": sweep_table(sweep, rows, labels)}
    report["gallery"] = gallery(report, plan, models, args.gallery)
    text = render_markdown(report)
    write_text(plan.out / "robustness.md", text + "\n")
    write_json(plan.out / "robustness.json", report)
    print(text)
    print(f"wrote {plan.out / 'robustness.md'}, robustness.json, plots/ and gallery/")
    return report


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--checkpoint", action="append", help="a trained model (file or pretrained name); repeatable. "
                                                          "The first model is the one the others are compared to")
    ap.add_argument("--label", action="append", help="the name of the matching --checkpoint in the tables")
    ap.add_argument("--method", action="append", help="a non-learned method by name (e.g. ipbasic-extrapolate)")
    ap.add_argument("--sweeps", help=f"comma-separated subset of: {', '.join(SWEEP_NAMES)}")
    ap.add_argument("--out", default=str(DEFAULT_OUT), help="results and cache folder")
    ap.add_argument("--preset", default="fullsyn-cpu", help="data-engine preset")
    ap.add_argument("--base", nargs="*", help=f"key=value engine overrides for every point (after {' '.join(BASE)})")
    ap.add_argument("--seed", type=int, default=SEED, help="scene seed (training uses 0)")
    ap.add_argument("--sequences", type=int, default=3, help="sequences per point")
    ap.add_argument("--frames", type=int, default=4, help="frames per sequence")
    ap.add_argument("--first-sequence", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="1 sequence x 2 frames, the two ends of each sweep")
    ap.add_argument("--workers", type=int, default=2, help="points generated in parallel")
    ap.add_argument("--threads", type=int, default=1, help="torch and numba threads for the evaluation (0: their "
                                                            "defaults; more threads than free cores are much slower)")
    ap.add_argument("--device", default="auto")
    ap.add_argument("--no-ema", action="store_true", help="raw weights even where EMA weights exist")
    ap.add_argument("--gallery", type=int, default=6, help="failure-case panels at most")
    ap.add_argument("--no-progress", action="store_true")
    return ap


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    try:
        run(args, argv)
    except EventDCError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
