"""Design experiments after cpu-bench v2's first run (docs/benchmark.md, "Rounds 2" to "4"): the
benchmark's training data and protocol, scored on its val split only, so that no test set steers the
design.

    python benchmarks/design.py data        # fullsyn-cpu's train + val scenes again, event_window=sweep; its val
                                            # scenes as recorded, with an aligned LiDAR, without blur, with
                                            # standing pedestrians; round 4's pilot data (sequences 120-259,
                                            # ambiguous); round 5's (the same sequences at night);
                                            # the larger design split (80 val sequences of seed 3)
    python benchmarks/design.py train --only eventdc-tiny-gate eventdc-tiny-sweep [--seed 0] [--jobs 2]
    python benchmarks/design.py report      # -> runs/design/report.md
    python benchmarks/design.py report --rounds-only   # rounds 6 to 26's tables alone -> runs/design/rounds.md

Runs are configs/design/NAME.yaml at a seed: ``runs/design/NAME`` (seed 0) or ``NAME.seedS``. The
report's tables: the val RMSE of every design run beside cpu-bench's eventdc-tiny before round 3, its
no-events twin and OGNI-DC (their committed val histories); how well each model's per-point score
finds the misaligned LiDAR points (ROC AUC, by region); where each model's moving-object error lies
relative to those points; for a gated model, its val RMSE at other gates (the gate is a threshold
at inference, so one training shows what dropping more or fewer points does); round 3: what a perfect
motion mask would let a model gain by taking the closest LiDAR point on moving objects, and how well
the motion-fill models find the moving objects; round 4: that probability's AUC with an aligned LiDAR
and without blur, by class of road user on scenes where some stand still, and the window oracle
(what choosing the motion fill's window per pixel or per object would be worth); round 5: round 3's shipped
eventdc-tiny and its twin by lighting and with the LiDAR deskewed by the engine's ground truth (the
deskew oracle), a night-only pilot, and the learned deskew (``deskew_max_px``); rounds 6 to 22, 25 and 26: the
candidates against round 5's preset (rounds 18 to 22: against round 17's, the preset since; rounds 25 and 26:
against round 17's config retrained on round 25's machine and code), by a rule fixed before each
round, on the val split and on the larger design split; round 19's probe of the moving objects' top rows;
rounds 14 to 17's probe there: each deskew model with its points moved by zero, its learned and the engine's
exact displacement, and each model's events' share against its twin; rounds 23 and 24 there: a weight average
for eventdc-tiny and OGNI-DC, each run against its own raw weights; round 27 there at 8000 steps; round 28's
premise there: the shipped pair with each moving pixel above its LiDAR points given the topmost point below it (not
trained). Scores are cached in benchmarks/results/design/, so the report rebuilds on a clone.
"""

from __future__ import annotations

import datetime
import functools
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs" / "design"
RUNS = ROOT / "runs" / "design"
RESULTS = ROOT / "benchmarks" / "results" / "design"
BENCH_RUNS = ROOT / "runs" / "cpu-bench"
BENCH_RESULTS = ROOT / "benchmarks" / "results" / "cpu-bench"
DATA = ROOT / "data" / "cpu-bench" / "fullsyn-cpu"
SWEEP_DATA = ROOT / "data" / "cpu-bench" / "fullsyn-cpu-sweep"
# fullsyn-cpu's train (0-239) and val (240-259) sequences; sequence k of a seed is the same scene anywhere.
SWEEP_SYNTH = ["--seed", "0", "--sequences", "260", "--val-sequences", "20", "--test-sequences", "0",
               "--frames-per-seq", "10", "event_window=sweep"]
# Round 4's diagnosis: the val scenes again (same scenes, events and GT), with a LiDAR that is aligned
# with the image (a 1 MHz sweep without latency: every return at the image's instant), and without blur.
VAL_VARIANTS = {
    "aligned LiDAR": (ROOT / "data" / "cpu-bench" / "fullsyn-cpu-val-aligned", ["lidar_rate_hz=1000000", "lidar_latency_us=0"]),
    "no blur": (ROOT / "data" / "cpu-bench" / "fullsyn-cpu-val-noblur", ["motion_blur=false", "radial_blur_strength=0"]),
}
# And with pedestrians standing still where others walk (twice the walkers' density): the models never
# saw one in training, where every pedestrian walks.
STANDING_DATA = (ROOT / "data" / "cpu-bench" / "fullsyn-cpu-val-standing", ["standing_pedestrians_per_100m=12"])
# The round-4 pilot's data: fullsyn-cpu's sequences 120-259 (the last 20 are the val scenes) with half the
# pedestrians standing and half the oncoming vehicles stopped in their lane.
AMBIGUOUS_DATA = ROOT / "data" / "cpu-bench" / "fullsyn-cpu-ambiguous"
AMBIGUOUS_SYNTH = ["--seed", "0", "--first-sequence", "120", "--sequences", "140", "--val-sequences", "20",
                   "--test-sequences", "0", "--frames-per-seq", "10", "standing_pedestrians_per_100m=6",
                   "stopped_vehicle_share=0.5"]
# The val scenes as recorded, on their own (round 5's lighting table reads them without the training set).
VAL_DATA = ROOT / "data" / "cpu-bench" / "fullsyn-cpu-val"
# The weights shipped after design round 3 (cpu-bench's seed-0 runs of that preset) that round 5 diagnoses
# by lighting and with the deskew oracle; round 5 then replaced them. Their sha256, so that a missing cache
# is never silently recomputed with other weights (commit 99cbb16 holds the files).
SHIPPED = {"eventdc-tiny": "228686d6473d8be435a564436df2a5bd3ca112970ed98170d09fc01e4803c080",
           "eventdc-tiny-no-events": "b99acb61dc12e4201c7f03da06e304faea2cb5b24487d4a2cbed2ee49963c0aa"}
LIGHTINGS = ("day", "dusk", "night")
# Round 5's pilot: the same sequences at night (25 ms exposure, dim, more event noise), where the shipped
# eventdc-tiny leads its twin most on the val scenes (``by-lighting`` table).
NIGHT_DATA = ROOT / "data" / "cpu-bench" / "fullsyn-cpu-night"
NIGHT_SYNTH = ["--seed", "0", "--first-sequence", "120", "--sequences", "140", "--val-sequences", "20",
               "--test-sequences", "0", "--frames-per-seq", "10", "lighting=night"]
# The ROC AUCs of the road-user table: moving class against still class.
USER_AUCS = {"AUC pedestrians": ("walking pedestrians", "standing pedestrians"),
             "AUC moving / parked vehicles": ("moving vehicles", "parked vehicles"),
             "AUC moving / stopped vehicles": ("moving vehicles", "stopped vehicles")}
# Body labels of the synthetic scenes (eventdc.synth.scene), by class and motion.
ROAD_USERS = {"walking pedestrians": ("walking pedestrian", "crossing pedestrian"),
              "standing pedestrians": ("standing pedestrian",),
              "moving vehicles": ("oncoming vehicle", "overtaking vehicle", "leading vehicle", "crossing vehicle"),
              "parked vehicles": ("parked vehicle",), "stopped vehicles": ("stopped vehicle",)}
VAL_SYNTH = ["--seed", "0", "--first-sequence", "240", "--sequences", "20", "--val-sequences", "20",
             "--test-sequences", "0", "--frames-per-seq", "10"]
# The larger design split (2026-12-23): 80 sequences of a seed no design, training or test set used (3), all
# val, since the 20 val sequences of seed 0 rank OGNI-DC's two seeds the other way round from every test set
# and put eventdc-tiny 0.6 % behind OGNI-DC where the test sets put it 1.4-5.5 % behind.
VAL3_DATA = ROOT / "data" / "cpu-bench" / "fullsyn-cpu-val3"
VAL3_SYNTH = ["--seed", "3", "--sequences", "80", "--val-sequences", "80", "--test-sequences", "0",
              "--frames-per-seq", "10"]
# Window sizes of the window oracle (round 4).
ORACLE_WINDOWS = (3, 5, 7, 9, 13, 17, 25)
# cpu-bench v2's eventdc-tiny before round 3 (no motion fill) and its twin, as trained then (their val
# histories and diagnoses are kept in RESULTS as *-v2*), and OGNI-DC, the best RGB-D baseline on val.
REFERENCES = ("eventdc-tiny-v2", "eventdc-tiny-v2.seed1", "eventdc-tiny-v2-no-events", "eventdc-tiny-v2-no-events.seed1",
              "ognidc-cpu")
# The reference runs that the detector and anatomy tables also diagnose (seed 0; the rest of their
# rows is the val table).
DIAGNOSED = ("eventdc-tiny-v2", "eventdc-tiny-v2-no-events", "ognidc-cpu")
# Round 4 diagnoses the frozen round-3 design (today's eventdc-tiny preset) and its twin.
ROUND4_DIAGNOSED = "eventdc-tiny-motion-last"
# The same preset and twin in seed 1: cpu-bench's runs (a design run and a cpu-bench run of one config
# and seed are the same run).
ROUND4_SEED1 = ("eventdc-tiny.seed1", "eventdc-tiny-no-events.seed1")
# Round 4's pilot on scenes where class and place do not say what moves, and its twin.
PILOT = ("eventdc-tiny-ambiguous", "eventdc-tiny-ambiguous-no-events", "eventdc-tiny-ambiguous.seed1",
         "eventdc-tiny-ambiguous-no-events.seed1")
REGIONS = ("lidar_fov", "lidar_fov_dynamic", "dynamic", "static")


def seed_mean(scores: list[dict]) -> dict[str, float]:
    """Each region's RMSE averaged over the seeds' scores."""
    return {r: sum(s[r] for s in scores) / len(scores) for r in REGIONS}


GATES = (0.15, 0.3, 0.6, 0.999)
MAX_DEPTH_M = 80.0


# benchmarks/pilot.py, beside this script, has the suite plumbing; imported where needed, so that the
# tests can load this file without benchmarks/ on the path.


def variants() -> list[str]:
    return sorted(p.stem for p in CONFIGS.glob("[!_]*.yaml"))


def cmd_data(args) -> None:
    from pilot import log

    synth = [sys.executable, "-m", "eventdc", "synth", "--preset", "fullsyn-cpu", "--workers", str(args.workers)]
    variants = ((VAL_DATA, []), *VAL_VARIANTS.values(), STANDING_DATA)
    for out, extra in ((SWEEP_DATA, SWEEP_SYNTH), *((root, VAL_SYNTH + o) for root, o in variants),
                       (AMBIGUOUS_DATA, AMBIGUOUS_SYNTH), (NIGHT_DATA, NIGHT_SYNTH), (VAL3_DATA, VAL3_SYNTH)):
        cmd = [*synth, "--out", str(out), *extra]
        log(" ".join(cmd[2:]))
        subprocess.run(cmd, check=True, cwd=ROOT)


def run_name(name: str, seed: int) -> str:
    return name if seed == 0 else f"{name}.seed{seed}"


def _train(item: tuple[str, int]) -> str:
    from pilot import train_run

    name, seed = item
    run = run_name(name, seed)
    return train_run(CONFIGS / f"{name}.yaml", RUNS / run, f"design-{run}", seed)


def cmd_train(args) -> None:
    from pilot import train_variants

    train_variants(CONFIGS, args, _train)


def _history(run: str) -> list[dict] | None:
    """A run's val history: the design run's (as kept in the results), else cpu-bench's committed one."""
    for path in (RESULTS / f"{run}.val_history.json", BENCH_RESULTS / f"{run}.val_history.json"):
        if path.is_file():
            return json.loads(path.read_text())
    return None


def _checkpoint(run: str) -> Path | None:
    """A finished run's final weights (None while it trains: its last validation is short of its steps)."""
    import yaml

    for folder in (RUNS / run, BENCH_RUNS / run):
        path, history = folder / "checkpoints" / "last.pt", folder / "val_history.json"
        if path.is_file() and history.is_file():
            steps = yaml.safe_load((folder / "config.yaml").read_text())["train"]["steps"]
            return path if json.loads(history.read_text())[-1]["step"] >= steps else None
    return None


def roc_auc(score: np.ndarray, positive: np.ndarray) -> float:
    """Area under the ROC curve of ``score`` for the ``positive`` labels (Mann-Whitney U, ties averaged)."""
    order = np.argsort(score, kind="stable")
    ranks = np.empty(len(score))
    sorted_scores = score[order]
    # Average ranks over ties, so that a constant score gives exactly 0.5.
    _, first, counts = np.unique(sorted_scores, return_index=True, return_counts=True)
    average = first + (counts + 1) / 2.0
    ranks[order] = np.repeat(average, counts)
    n_pos, n_neg = int(positive.sum()), int((~positive).sum())
    if not n_pos or not n_neg:
        return float("nan")
    return float((ranks[positive].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))


def _val_items(ckpt: Path, method) -> list[dict]:
    """The val samples of the data a run was trained on (its config.yaml's data.root), decoded once per
    folder and data config for the whole report (the diagnoses of every run share them)."""
    import yaml

    config = yaml.safe_load((ckpt.parents[1] / "config.yaml").read_text())
    return _decoded_val(str(ROOT / config["data"]["root"]), json.dumps(method.data_config, sort_keys=True))


@functools.lru_cache(maxsize=2)  # the benchmark's data and the sweep re-render: ~0.3 GB each
def _decoded_val(root: str, data_config: str) -> list[dict]:
    from eventdc.runtime.data import build_eval_dataset

    dataset = build_eval_dataset(root, "val", json.loads(data_config))
    return [dataset[i] for i in range(len(dataset))]


def _diagnosis(run: str, kind: str, compute) -> dict | None:
    """``compute(method, items)`` of a finished run, cached as ``RESULTS/RUN.KIND.json``; ``items()``
    decodes the val samples. None for a run still training or one ``compute`` does not apply to."""
    from eventdc.metrics import write_json
    from eventdc.runtime.scoring import load_method

    cached = RESULTS / f"{run}.{kind}.json"
    if cached.is_file():
        return json.loads(cached.read_text())
    ckpt = _checkpoint(run)
    if ckpt is None:
        return None
    method = load_method(str(ckpt))
    result = compute(method, lambda: _val_items(ckpt, method))
    if result is not None:
        write_json(cached, result)
    return result


def _shipped_diagnosis(name: str, kind: str, compute) -> dict:
    """``compute(method, items)`` of a shipped model (``eventdc pretrained list``) on ``VAL_DATA``, cached
    as ``RESULTS/shipped-NAME.KIND.json``."""
    from eventdc.metrics import write_json
    from eventdc.pretrained import pretrained_path
    from eventdc.runtime.scoring import load_method

    from eventdc.pretrained import read_index

    cached = RESULTS / f"shipped-{name}.{kind}.json"
    if cached.is_file():
        return json.loads(cached.read_text())
    if read_index().get(name, {}).get("sha256") != SHIPPED[name]:
        raise SystemExit(f"{cached.name} is missing and today's shipped {name} is not the one round 5 diagnosed: "
                         f"put back design round 3's weights (git show 99cbb16:src/eventdc/weights/{name}.pt)")
    method = load_method(str(pretrained_path(name)))
    result = compute(method, lambda: _decoded_val(str(VAL_DATA), json.dumps(method.data_config, sort_keys=True)))
    write_json(cached, result)
    return result


def _by_lighting(method, items) -> dict:
    """Val RMSE by region of the val scenes of each lighting (the scene's, rebuilt from synth.yaml),
    with the benchmark's per-image metrics, and the scene count of each."""
    import torch
    import yaml

    from eventdc.metrics import MetricAccumulator
    from eventdc.runtime.scoring import quantize_depth

    params = json.dumps(yaml.safe_load((VAL_DATA / "synth.yaml").read_text()), sort_keys=True)
    accumulators = {light: MetricAccumulator(max_depth=MAX_DEPTH_M) for light in LIGHTINGS}
    scenes = {light: set() for light in LIGHTINGS}
    model = method.model.eval()
    with torch.no_grad():
        for item in items():
            sequence = item["meta"]["sequence"]
            light = _scene_of(str(VAL_DATA), sequence, params).lighting
            batch = _batch(item)
            pred = model(batch)["pred"][0, 0].numpy()
            accumulators[light].add(quantize_depth(pred), item["gt"][0].numpy(), batch["motion"][0, 0].numpy() > 0,
                                    quantize_depth(batch["sparse"][0, 0].numpy()))
            scenes[light].add(sequence)
    return {light: {"scenes": len(scenes[light]), **{r: acc.result()[r]["rmse_mm"] for r in REGIONS}}
            for light, acc in accumulators.items() if scenes[light]}


def _deskewed_sparse(item: dict, params: dict) -> dict[str, np.ndarray]:
    """The sample's LiDAR scan again (the engine is a pure function of synth.yaml), projected as recorded,
    and deskewed with the engine's ground truth: every return moved to where its surface point is at the
    image instant, with that instant's depth or with its measured one (the same z-buffer and occlusion
    window as the recorded map)."""
    from eventdc.geometry import project_points
    from eventdc.synth.engine import _rng, frame_time_us

    sequence, index = item["meta"]["sequence"], int(item["meta"]["index"])
    engine = _engine_of(str(VAL_DATA), sequence, json.dumps(params, sort_keys=True))
    scan = engine.lidar.scan(frame_time_us(engine.cfg, index), _rng(engine.seed, engine.sequence, index, 2))
    H, W = item["gt"].shape[-2:]
    window = engine.cfg.lidar_occlusion_window
    return {"as recorded": engine.lidar.sparse(scan),
            "deskewed (true depth)": project_points(scan.true_cam, engine.K, H, W, occlusion_window=window),
            "deskewed (measured depth)": project_points(scan.true_cam, engine.K, H, W, values=scan.points_cam[:, 2],
                                                        occlusion_window=window)}


def _deskew_oracle(method, items) -> dict:
    """Val RMSE by region of the model fed the LiDAR as recorded and deskewed by the engine's ground
    truth (``_deskewed_sparse``): what a perfect deskew of every return would give a model trained on
    the recorded LiDAR."""
    import torch
    import yaml

    from eventdc.metrics import MetricAccumulator
    from eventdc.runtime.scoring import quantize_depth

    params = yaml.safe_load((VAL_DATA / "synth.yaml").read_text())
    accumulators, model, mismatch = {}, method.model.eval(), 0
    with torch.no_grad():
        for item in items():
            variants = _deskewed_sparse(item, params)
            recorded = item["sparse"][0].numpy()
            mismatch += int(np.count_nonzero(np.abs(quantize_depth(variants["as recorded"]) - quantize_depth(recorded)) > 1e-3))
            for name, sparse in variants.items():
                batch = _batch(dict(item, sparse=torch.from_numpy(sparse)[None]))
                pred = model(batch)["pred"][0, 0].numpy()
                acc = accumulators.setdefault(name, MetricAccumulator(max_depth=MAX_DEPTH_M))
                acc.add(quantize_depth(pred), item["gt"][0].numpy(), batch["motion"][0, 0].numpy() > 0,
                        quantize_depth(sparse))
    return {"recomputed_pixels_differing": mismatch,
            **{n: {r: acc.result()[r]["rmse_mm"] for r in REGIONS} for n, acc in accumulators.items()}}


def _deskew_epe(method, items) -> dict | None:
    """A deskew model's end-point error (px) on the val points of moving objects and of the rest,
    against the engine's lidar_motion, beside the zero predictor's (no deskew). None for other models."""
    import torch

    from eventdc.config import DEFAULTS
    from eventdc.runtime.data import make_dataset

    if not getattr(method.model.config, "deskew_max_px", 0):
        return None
    data = {**DEFAULTS["data"], **method.data_config, "root": str(DATA)}
    dataset = make_dataset({**data, "options": {**(data.get("options") or {}), "lidar_motion": True}}, "val")
    sums = {region: np.zeros(3) for region in ("moving", "static")}
    model = method.model.eval()
    with torch.no_grad():
        for index in range(len(dataset)):
            item = dataset[index]
            predicted = model(_batch(item))["lidar_displacement"][0]
            target, points, moving = item["lidar_motion"], item["sparse"][0] > 0, item["motion"][0] > 0
            error = torch.linalg.vector_norm(predicted - target, dim=0)
            zero = torch.linalg.vector_norm(target, dim=0)
            for region, mask in (("moving", points & moving), ("static", points & ~moving)):
                sums[region] += [float(error[mask].sum()), float(zero[mask].sum()), int(mask.sum())]
    return {region: {"epe_px": e / n, "zero_predictor_px": z / n, "points": int(n)} for region, (e, z, n) in sums.items()}


def _batch(item: dict) -> dict:
    """A decoded val sample as a batch of one (every input a model may read)."""
    return {k: v[None] for k, v in item.items() if hasattr(v, "shape")}


def _moving_detector(method, items) -> dict | None:
    """ROC AUC of a motion-fill model's per-pixel "moving object" probability against the motion masks,
    over the pixels with GT, and its mean on moving / static pixels."""
    import torch

    head = getattr(method.model, "residual_head", None)
    if head is None or not head.motion_fill:
        return None
    model = method.model.eval()
    scores, labels = [], []
    with torch.no_grad():
        for item in items():
            has = (item["gt"] > 0) & (item["gt"] <= MAX_DEPTH_M)
            scores.append(model(_batch(item))["moving"][0][has].numpy())
            labels.append((item["motion"] > 0)[has].numpy())
    s, y = np.concatenate(scores), np.concatenate(labels)
    return {"auc": roc_auc(s, y), "moving_share": float(y.mean()), "mean_moving": float(s[y].mean()),
            "mean_static": float(s[~y].mean())}


def _moving_detector_on_variants(method, items) -> dict | None:
    """``_moving_detector`` on the val split as recorded and on each of ``VAL_VARIANTS``: if a model
    without events still finds the moving objects with an aligned LiDAR and without blur, it reads
    them from the scene's layout and appearance, not from their motion."""
    result = {"as recorded": _moving_detector(method, items)}
    if result["as recorded"] is None:
        return None
    for name, (root, _) in VAL_VARIANTS.items():
        if not (root / "splits" / "val.txt").is_file():
            raise SystemExit(f"{root} is missing: run python benchmarks/design.py data")
        variant = _decoded_val(str(root), json.dumps(method.data_config, sort_keys=True))
        result[name] = _moving_detector(method, lambda: variant)
    return result


def _road_user_labels(root: Path, item: dict) -> np.ndarray:
    """Per pixel of a sample of an engine folder, the scene's body label of the instance there ("" for
    stuff), from the scene rebuilt from the folder's synth.yaml (a scene is a pure function of it)."""
    import cv2
    import yaml

    params = yaml.safe_load((root / "synth.yaml").read_text())
    sequence, index = item["meta"]["sequence"], item["meta"]["index"]
    scene = _scene_of(str(root), sequence, json.dumps(params, sort_keys=True))
    instance = cv2.imread(str(root / sequence / "instance" / f"{index:06d}.png"), cv2.IMREAD_UNCHANGED)
    labels = np.array(["", *scene.labels], dtype=object)  # instance id = body index + 1
    return labels[instance.astype(np.int64)]


@functools.lru_cache(maxsize=32)
def _scene_of(root: str, sequence: str, params_json: str):
    from eventdc.synth.engine import SequenceEngine

    params = json.loads(params_json)
    return SequenceEngine(_scene_config(params), params["seed"], int(sequence.split("_")[1]),
                          params["frames_per_seq"]).scene


def _scene_config(params: dict):
    from eventdc.synth.config import make_config

    return make_config(params["preset"], params["config"])


@functools.lru_cache(maxsize=4)
def _engine_of(root: str, sequence: str, params_json: str):
    from eventdc.synth.engine import SequenceEngine

    params = json.loads(params_json)
    return SequenceEngine(_scene_config(params), params["seed"], int(sequence.split("_")[1]), params["frames_per_seq"],
                          scene=_scene_of(root, sequence, params_json))


def _road_user_detector(method, items, root: Path | None = None) -> dict | None:
    """A motion-fill model's moving-object probability on the val scenes of ``root`` (default: those
    with standing pedestrians, ``STANDING_DATA``): its mean on each class of ``ROAD_USERS`` (pixels with
    GT), and the ROC AUC of walking against standing pedestrians, and of moving vehicles against parked
    and against stopped ones. A model that reads motion from the class and the place calls a standing
    pedestrian or a stopped vehicle moving."""
    import torch

    head = getattr(method.model, "residual_head", None)
    if head is None or not head.motion_fill:
        return None
    root = STANDING_DATA[0] if root is None else root
    if not (root / "splits" / "val.txt").is_file():
        raise SystemExit(f"{root} is missing: run python benchmarks/design.py data")
    model = method.model.eval()
    scores = {name: [] for name in ROAD_USERS}
    with torch.no_grad():
        for item in _decoded_val(str(root), json.dumps(method.data_config, sort_keys=True)):
            labels = _road_user_labels(root, item)
            has = ((item["gt"][0] > 0) & (item["gt"][0] <= MAX_DEPTH_M)).numpy()
            prob = model(_batch(item))["moving"][0, 0].numpy()
            for name, kinds in ROAD_USERS.items():
                scores[name].append(prob[has & np.isin(labels, kinds)])
    scores = {name: np.concatenate(v) for name, v in scores.items()}
    result = {f"mean on {name}": float(v.mean()) if v.size else float("nan") for name, v in scores.items()}
    result["pixels"] = {name: int(v.size) for name, v in scores.items()}
    for key, (moving, still) in USER_AUCS.items():
        s = np.concatenate([scores[moving], scores[still]])
        result[key] = roc_auc(s, np.arange(s.size) < scores[moving].size)
    return result


def _window_oracle(method, items) -> dict:
    """Val RMSE by region of the model's prediction with, on the GT moving pixels only, the closest
    point of a k×k window (each k of ``ORACLE_WINDOWS``; the prediction where the window has none),
    of the best of those windows per pixel, and of the best window per moving object (a connected
    component of the motion mask): what choosing the window well would be worth."""
    import cv2
    import torch

    from eventdc.metrics import MetricAccumulator
    from eventdc.models.propagation import closest_in_window
    from eventdc.runtime.scoring import quantize_depth

    model = method.model.eval()
    names = ("model", *(f"closest {k}x{k} on moving" for k in ORACLE_WINDOWS), "best window per pixel",
             "best window per moving object")
    accumulators = {n: MetricAccumulator(max_depth=MAX_DEPTH_M) for n in names}
    with torch.no_grad():
        for item in items():
            batch = _batch(item)
            sparse, moving = batch["sparse"], batch["motion"] > 0
            pred = model(batch)["pred"]
            candidates = torch.cat([torch.where(c > 0, c, pred) for c in
                                    (closest_in_window(sparse, k) for k in ORACLE_WINDOWS)])  # K×1×H×W
            gt = item["gt"][0].numpy()
            error = (candidates[:, 0].numpy() - gt) ** 2  # K×H×W
            per_pixel = np.take_along_axis(candidates[:, 0].numpy(), error.argmin(0)[None], 0)[0]
            per_object = pred[0, 0].numpy().copy()
            has_gt = (gt > 0) & (gt <= MAX_DEPTH_M)
            count, labels = cv2.connectedComponents(moving[0, 0].numpy().astype(np.uint8))
            for label in range(1, count):
                pixels = labels == label
                best = int(np.argmin([e[pixels & has_gt].sum() for e in error]))
                per_object[pixels] = candidates[best, 0].numpy()[pixels]
            mask = moving[0, 0].numpy()
            preds = (pred[0, 0].numpy(), *(np.where(mask, c, pred[0, 0].numpy()) for c in candidates[:, 0].numpy()),
                     np.where(mask, per_pixel, pred[0, 0].numpy()), per_object)
            points = quantize_depth(sparse[0, 0].numpy())
            for name, p in zip(names, preds):
                accumulators[name].add(quantize_depth(p), gt, mask, points)
    return {n: {r: acc.result()[r]["rmse_mm"] for r in REGIONS} for n, acc in accumulators.items()}


def _selection_oracle(method, items) -> dict:
    """Val RMSE by region (the benchmark's per-image metrics) of the model's prediction with, on the
    GT moving pixels only, IP-Basic's fill or the closest point of a 5x5 window (else the closest-
    depth fill) instead: what a perfect motion mask would let a model gain by switching to the
    closest-point rule on moving objects."""
    import torch

    from eventdc.metrics import MetricAccumulator
    from eventdc.models import build_model
    from eventdc.models.propagation import closest_depth_fill, closest_in_window
    from eventdc.runtime.scoring import quantize_depth

    model, ipbasic = method.model.eval(), build_model("ipbasic-extrapolate").eval()
    names = ("model", "ipbasic-extrapolate", "closest 5x5", "model, ipbasic on moving", "model, closest 5x5 on moving")
    accumulators = {n: MetricAccumulator(max_depth=MAX_DEPTH_M) for n in names}
    with torch.no_grad():
        for item in items():
            batch = _batch(item)
            sparse, moving = batch["sparse"], batch["motion"] > 0
            pred, filled = model(batch)["pred"], ipbasic(batch)["pred"]
            closest = closest_in_window(sparse, 5)
            closest = torch.where(closest > 0, closest, closest_depth_fill(sparse)[0])
            preds = (pred, filled, closest, torch.where(moving, filled, pred), torch.where(moving, closest, pred))
            gt, mask = item["gt"][0].numpy(), moving[0, 0].numpy()
            points = quantize_depth(sparse[0, 0].numpy())
            for name, p in zip(names, preds):
                accumulators[name].add(quantize_depth(p[0, 0].numpy()), gt, mask, points)
    return {n: {r: acc.result()[r]["rmse_mm"] for r in REGIONS} for n, acc in accumulators.items()}


def _detector(method, items) -> dict | None:
    """ROC AUC of the model's "this point is misaligned" score, on moving objects and elsewhere."""
    import torch

    from eventdc.losses import misaligned_points

    head = getattr(method.model, "residual_head", None)
    if head is None:
        return None  # no per-point score (a baseline, or the paper's head)
    kind = "misalignment" if head.misalignment_gate else "1 - lidar_trust"
    model = method.model.eval()
    scores, labels, moving = [], [], []
    with torch.no_grad():
        for item in items():
            out = model(_batch(item))
            score = out["misalignment"] if head.misalignment_gate else 1 - out["lidar_trust"]
            has = (item["sparse"] > 0) & (item["gt"] > 0) & (item["gt"] <= MAX_DEPTH_M)
            scores.append(score[0][has].numpy())
            labels.append(misaligned_points(item["sparse"], item["gt"])[has].numpy())
            moving.append((item["motion"] > 0)[has].numpy())
    s, y, m = (np.concatenate(v) for v in (scores, labels, moving))
    result = {"score": kind}
    for name, sel in (("moving", m), ("static", ~m)):
        result[name] = {"auc": roc_auc(s[sel], y[sel]), "misaligned_share": float(y[sel].mean()),
                        "mean_score_misaligned": float(s[sel][y[sel]].mean()),
                        "mean_score_aligned": float(s[sel][~y[sel]].mean())}
    return result


def _gate_sweep(method, items) -> dict | None:
    """Val RMSE by region of a gated model at each gate of ``GATES``."""
    from eventdc.runtime.scoring import evaluate

    head = getattr(method.model, "residual_head", None)
    if head is None or not head.misalignment_gate:
        return None
    trained, samples, result = head.misalignment_gate, items(), {}
    for gate in GATES:
        head.misalignment_gate = gate
        res = evaluate(method.model, samples, event_channels=method.event_channels, max_depth=MAX_DEPTH_M,
                       batch_size=4, progress=False)
        result[f"{gate:g}"] = {r: res[r]["rmse_mm"] for r in REGIONS}
    head.misalignment_gate = trained
    result["trained_gate"] = trained
    return result


# Round 6's diagnosis of where the LiDAR sees: today's shipped eventdc-tiny (round 5's preset, 4000 steps)
# against the shipped best RGB-D baseline.
FOV_DIAGNOSED = ("eventdc-tiny", "ognidc-cpu")
# Bands of a static lidar_fov pixel's distance to its nearest LiDAR point (px).
FOV_BANDS = {"at a point": (0.0, 0.0), "up to 1 px": (0.0, 1.0), "1-3 px": (1.0, 3.0), "farther than 3 px": (3.0, np.inf)}


def _static_fov_pixels(name: str):
    """For each val sample with LiDAR points, a shipped model's stored prediction and the GT (H×W, m), the
    lidar_fov mask, its static pixels to MAX_DEPTH_M, and each pixel's distance to the nearest point (px)."""
    import cv2
    import torch

    from eventdc.metrics import lidar_fov_mask
    from eventdc.pretrained import pretrained_path
    from eventdc.runtime.scoring import load_method, quantize_depth

    method = load_method(str(pretrained_path(name)))
    model = method.model.eval()
    with torch.no_grad():
        for item in _decoded_val(str(DATA), json.dumps(method.data_config, sort_keys=True)):
            pred = quantize_depth(model(_batch(item))["pred"][0, 0].numpy())
            gt, sparse = item["gt"][0].numpy(), quantize_depth(item["sparse"][0].numpy())
            fov = lidar_fov_mask(sparse)
            if fov is None:
                continue
            static = fov & (gt > 0) & (gt <= MAX_DEPTH_M) & (item["motion"][0].numpy() == 0)
            distance = cv2.distanceTransform((sparse == 0).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
            yield pred, gt, fov, static, distance


def _fov_anatomy(name: str) -> dict:
    """Round 6: where a shipped model's squared error on the static pixels of ``lidar_fov`` lies, by
    the pixel's distance to its nearest LiDAR point (val split), cached as
    ``RESULTS/shipped-NAME.fov-anatomy.json`` with the weights' sha256."""
    from eventdc.metrics import write_json
    from eventdc.pretrained import read_index

    cached = RESULTS / f"shipped-{name}.fov-anatomy.json"
    if cached.is_file():
        return json.loads(cached.read_text())
    sse, count = {b: 0.0 for b in FOV_BANDS}, {b: 0 for b in FOV_BANDS}
    for pred, gt, _, static, distance in _static_fov_pixels(name):
        squared = ((pred - gt) * 1000.0) ** 2
        for band, (low, high) in FOV_BANDS.items():
            inside = static & ((distance == 0) if high == 0 else (distance > low) & (distance <= high))
            sse[band] += float(squared[inside].sum())
            count[band] += int(inside.sum())
    total_sse, total = sum(sse.values()), sum(count.values())
    result = {"sha256": read_index()[name]["sha256"], "static_rmse_mm": (total_sse / total) ** 0.5,
              "bands": {b: {"pixel_share": count[b] / total, "sse_share": sse[b] / total_sse,
                            "rmse_mm": (sse[b] / max(count[b], 1)) ** 0.5} for b in FOV_BANDS}}
    write_json(cached, result)
    return result


# Round 9: the static lidar_fov pixels farther than 3 px from any LiDAR point (FOV_BANDS' last band), by
# rows below the top of lidar_fov, and the errors that carry their squared error.
FAR_ROWS = 20
FAR_ERRORS_M = (5.0, 10.0, 20.0)


def _far_pixels(name: str) -> dict:
    """Round 9: where a shipped model's error on the static lidar_fov pixels farther than 3 px from any
    LiDAR point lies (val split): within FAR_ROWS rows of the top of lidar_fov or below, and how much of
    it is in errors above FAR_ERRORS_M; cached as ``RESULTS/shipped-NAME.far-pixels.json`` with the
    weights' sha256."""
    from eventdc.metrics import write_json
    from eventdc.pretrained import read_index

    cached = RESULTS / f"shipped-{name}.far-pixels.json"
    if cached.is_file():
        return json.loads(cached.read_text())
    errors, top_rows = [], []
    for pred, gt, fov, static, distance in _static_fov_pixels(name):
        far = static & (distance > FOV_BANDS["farther than 3 px"][0])
        rows = np.arange(gt.shape[0])[:, None] - int(np.argmax(fov.any(1)))
        errors.append((pred - gt)[far])
        top_rows.append(np.broadcast_to(rows < FAR_ROWS, gt.shape)[far])
    error, top = np.concatenate(errors), np.concatenate(top_rows)
    squared = error ** 2
    result = {"sha256": read_index()[name]["sha256"], "rmse_mm": float(np.sqrt(squared.mean())) * 1000,
              "bias_mm": float(error.mean()) * 1000, "top_pixel_share": float(top.mean()),
              "top_sse_share": float(squared[top].sum() / squared.sum()),
              "errors": {f"{t:g}": {"pixel_share": float((np.abs(error) > t).mean()),
                                    "sse_share": float(squared[np.abs(error) > t].sum() / squared.sum())}
                         for t in FAR_ERRORS_M}}
    write_json(cached, result)
    return result


# Rounds 6 to 22: candidates against round 5's preset (its design runs, seeds 0 and 1; rounds 18 to 22 against
# round 17's), judged by a rule written down before each round's runs (docs/benchmark.md, "How the design was chosen").
PRESET_RUNS = ("eventdc-tiny-deskew-rays", "eventdc-tiny-deskew-rays.seed1")
# The same preset and seeds trained again on the candidates' code (2026-12-23): the runs above are of the
# 2026-12-17 code, and a change of float rounding alone moved their val lidar_fov by 0.9-1.8 %.
RERUN_RUNS = ("eventdc-tiny-deskew-rays-rerun", "eventdc-tiny-deskew-rays-rerun.seed1")
# Round 17's runs: eventdc-tiny's preset since 2026-12-24, so the reference of the rounds after it.
ROUND17_RUNS = ("eventdc-tiny-deskew-rays-event-time", "eventdc-tiny-deskew-rays-event-time.seed1")
# Round 17's config trained again on round 25's machine (a 2-core AMD EPYC) and code: round 25's reference.
ROUND17_RERUN_RUNS = ("eventdc-tiny-deskew-rays-event-time-rerun", "eventdc-tiny-deskew-rays-event-time-rerun.seed1")
CANDIDATES = {"eventdc-tiny-deskew-rays-mean-fill": 6, "eventdc-tiny-deskew-rays-no-ldf": 6,
              "eventdc-tiny-deskew-rays-w03": 6, "eventdc-tiny-deskew-rays-reach": 7,
              "eventdc-tiny-deskew-rays-fill-level": 8, "eventdc-tiny-deskew-rays-body": 9,
              "eventdc-tiny-deskew-rays-integrate": 10, "eventdc-tiny-deskew-rays-body-integrate": 11,
              "eventdc-tiny-deskew-rays-integrate-residual": 12, "eventdc-tiny-deskew-rays-integrate4": 13,
              "eventdc-tiny-deskew-rays-w3": 14, "eventdc-tiny-deskew-rays-w3-branch": 15,
              "eventdc-tiny-deskew-rays-corr": 16, "eventdc-tiny-deskew-rays-event-time": 17,
              "eventdc-tiny-deskew-rays-event-time-pool": 18, "eventdc-tiny-deskew-rays-event-time-ema2": 19,
              "eventdc-tiny-deskew-rays-event-time-no-ema": 19, "eventdc-tiny-deskew-rays-event-time-ema-depth": 20,
              "eventdc-tiny-deskew-rays-event-time-ema2-integrate4": 21, "eventdc-tiny-deskew-rays-event-time-ema1": 22,
              "eventdc-tiny-deskew-rays-event-time-integrate4": 25,
              "eventdc-tiny-deskew-rays-event-time-integrate4-w03": 26}
LAST_ROUND = max(CANDIDATES.values())
# The report's last round: round 27 is an 8000-step pair judged apart from the 2000-step candidates (_round27_lines).
LAST_REPORTED_ROUND = 27
JUDGED = ("lidar_fov", "lidar_fov_dynamic", "dynamic")
# Rounds whose candidates are for the latency: judged by non-inferiority (at most 1 % worse on each judged
# region), their cost by benchmarks/tiny_head_cost.py.
LATENCY_ROUNDS = (19, 20, 22)


def verdict(change: dict[str, float], round_: int = 0) -> str:
    """The rounds' rule on a candidate's mean change against the preset (fractions, + = worse): (a) better on
    lidar_fov and at most 1 % worse on both moving regions, or (b) at least 3 % better on both moving
    regions and at most 1 % worse on lidar_fov. A latency round's: at most 1 % worse on all three."""
    if round_ in LATENCY_ROUNDS:
        return "accuracy holds" if max(change[r] for r in JUDGED) <= 0.01 else "no"
    moving = (change["lidar_fov_dynamic"], change["dynamic"])
    if change["lidar_fov"] < 0 and max(moving) <= 0.01:
        return "adopt (a)"
    if max(moving) <= -0.03 and change["lidar_fov"] <= 0.01:
        return "adopt (b)"
    return "no"


def early_stop(seed0: dict[str, float], preset: list[dict[str, float]]) -> bool:
    """The rounds' early stop: a candidate whose seed 0 is worse than both preset seeds on lidar_fov and on
    lidar_fov_dynamic gets no seed 1."""
    return all(seed0[r] > max(p[r] for p in preset) for r in ("lidar_fov", "lidar_fov_dynamic"))


def _rounds_rows(score, references: dict[str, tuple[str, str]], first_rounds: dict[str, int] | None = None,
                 last_rounds: dict[str, int] | None = None) -> list[str]:
    """The candidates table: each seed's RMSE (``score(run)``, by region) and, against each reference (a label
    and the preset's two runs), the change of the two-seed mean and the rule's verdict, for the rounds from the
    reference's first round (``first_rounds``) to its last (``last_rounds``; default all); a seed 0 alone gets
    the early stop's verdict. A reference that is not itself a candidate is listed under its first round (round 5
    without one). No table without a reference's scores."""
    presets = {label: [score(run) for run in runs] for label, runs in references.items()}
    presets = {label: runs for label, runs in presets.items() if None not in runs}
    if not presets:
        return []
    rows = []
    preset_rows = [(runs[0], (first_rounds or {}).get(label, 5))
                   for label, runs in references.items() if runs[0] not in CANDIDATES]
    for name, round_ in [*preset_rows, *CANDIDATES.items()]:
        seeds = [s for s in (score(name), score(f"{name}.seed1")) if s]
        if not seeds:
            continue
        cells = [" / ".join(f"{s[r]:.0f}" for s in seeds) for r in REGIONS]
        for label, preset in presets.items():
            if (name == references[label][0] or round_ < (first_rounds or {}).get(label, 0)
                    or round_ > (last_rounds or {}).get(label, round_)):
                cells += ["-", "-"]
            elif len(seeds) == 1:
                cells += ["seed 0 only", "no (seed 0 worse than both preset seeds)" if early_stop(seeds[0], preset)
                          else "pending (no seed 1)"]
            else:
                change = {r: (seeds[0][r] + seeds[1][r]) / (preset[0][r] + preset[1][r]) - 1 for r in REGIONS}
                cells += [" / ".join(f"{change[r] * 100:+.1f} %" for r in JUDGED), verdict(change, round_)]
        rows.append(f"| {round_} | {name} | " + " | ".join(cells) + " |")
    return rows


def _val_score(run: str) -> dict | None:
    """A run's last val RMSE by region (its history)."""
    history = _history(run)
    return {r: history[-1][f"{r}/rmse_mm"] for r in REGIONS} if history else None


# The larger design split's runs besides the candidates and the preset: eventdc-tiny and its twin as shipped from
# 2026-12-17 to -24 (round 5's preset at 4000 steps; cached scores, their weights are in git history), rounds 13
# and 17's confirmations at 4000 steps (17's beside the preset's twin trained again at 4000 steps), and OGNI-DC's
# two seeds at the common budget (seed 0: the shipped weights).
VAL3_REFERENCES = {"round5-shipped eventdc-tiny": None, "round5-shipped eventdc-tiny-no-events": None,
                   "eventdc-tiny-deskew-rays-integrate4-4k": None, "eventdc-tiny-deskew-rays-integrate4-no-events-4k": None,
                   "eventdc-tiny-deskew-rays-event-time-4k": None, "eventdc-tiny-deskew-rays-event-time-4k.seed1": None,
                   "eventdc-tiny-deskew-rays-no-events-rerun-4k": None, "eventdc-tiny-deskew-rays-no-events-rerun-4k.seed1": None,
                   "ognidc-cpu": "ognidc-cpu", "ognidc-cpu.seed1": None}


@functools.lru_cache(maxsize=1)  # 800 samples of 256x128 are ~1.5 GB: one data config at a time
def _decoded_val3(data_config: str) -> list[dict]:
    from eventdc.runtime.data import build_eval_dataset

    dataset = build_eval_dataset(str(VAL3_DATA), "val", json.loads(data_config))
    return [dataset[i] for i in range(len(dataset))]


def _val3_cached(run: str, kind: str, compute, pretrained: str | None = None, use_ema: bool = True) -> dict | None:
    """``compute(method, checkpoint)`` of a finished run (or of the shipped model ``pretrained``) on the larger design
    split, cached as ``RESULTS/RUN.KIND.json``; None while it trains, without the data, or where ``compute``
    returns None. ``use_ema=False`` loads a weight-averaged run's raw weights."""
    from eventdc.metrics import write_json
    from eventdc.pretrained import pretrained_path
    from eventdc.runtime.scoring import load_method

    cached = RESULTS / f"{run.replace(' ', '-')}.{kind}.json"
    if cached.is_file():
        return json.loads(cached.read_text())
    ckpt = pretrained_path(pretrained) if pretrained else _checkpoint(run)
    if ckpt is None or not VAL3_DATA.is_dir():
        return None
    result = compute(load_method(str(ckpt), use_ema=use_ema), ckpt)
    if result is not None:
        write_json(cached, result)
    return result


def _val3_score(run: str, pretrained: str | None = None, use_ema: bool = True) -> dict | None:
    """A finished run's (or a shipped model's) RMSE by region on the larger design split, GT to 80 m, cached
    as ``RESULTS/RUN.val3.json`` (``RUN.val3-raw.json`` for a weight-averaged run's raw weights, ``use_ema=False``);
    None while it trains or without the data."""
    from eventdc.pretrained import sha256_file
    from eventdc.runtime.scoring import evaluate

    def score(method, ckpt: Path) -> dict:
        items = _decoded_val3(json.dumps(method.data_config, sort_keys=True))
        results = evaluate(method.model, items, batch_size=4, max_depth=MAX_DEPTH_M,
                           event_channels=method.event_channels, progress=False)
        return {"sha256": sha256_file(ckpt), "samples": len(items), **{r: results[r]["rmse_mm"] for r in REGIONS}}

    return _val3_cached(run, "val3" if use_ema else "val3-raw", score, pretrained, use_ema)


# Round 17's preset at 8000 steps, seeds 0 and 1: cpu-bench's eventdc-tiny.steps8000 runs from 2026-12-24 until round 27
# replaced them (cached val3 scores; seed 0's weights, the shipped ones of that time, are in git history).
ROUND17_8K_RUNS = ("round17 eventdc-tiny.steps8000", "round17 eventdc-tiny.steps8000.seed1")


# Round 23: a debiased average of the weights (train.ema_decay, no latency), for eventdc-tiny (round 17's preset) and
# for OGNI-DC, so that its gain is judged against the best RGB-D baseline's. Each run's raw final weights are its own
# control (the average does not change the training); the references' runs check that today's code trains as theirs.
# Round 24: eventdc-tiny's at the shipped pair's 8000 steps (references: the shipped pair's runs).
WEIGHT_AVERAGE_RUNS = {23: {"eventdc-tiny": ("eventdc-tiny-deskew-rays-event-time-wavg", ROUND17_RUNS),
                            "ognidc-cpu": ("ognidc-cpu-wavg", ("ognidc-cpu", "ognidc-cpu.seed1"))},
                       24: {"eventdc-tiny": ("eventdc-tiny-deskew-rays-event-time-wavg-8k",
                                             ROUND17_8K_RUNS)}}


def weight_average_verdict(tiny: dict[str, float], ognidc: dict[str, float]) -> str:
    """Round 23's rule on the paired changes (two-seed means of average / raw - 1, + = worse): worth proposing as a
    protocol change iff eventdc-tiny gains at least 1 point more than OGNI-DC on lidar_fov and loses at most 1 % on
    each moving region."""
    gap = round(tiny["lidar_fov"] - ognidc["lidar_fov"], 12)  # so that exactly one point is one point
    if gap <= -0.01 and max(tiny["lidar_fov_dynamic"], tiny["dynamic"]) <= 0.01:
        return "propose the protocol change"
    return "no"


def weight_average_8k_verdict(tiny: dict[str, float]) -> str:
    """Round 24's rule on eventdc-tiny's paired change at 8000 steps: OGNI-DC's 8000-step runs with the same average
    come next (under round 23's rule) iff the average gains at least 1 % on lidar_fov and loses at most 1 % on each
    moving region."""
    if round(tiny["lidar_fov"], 12) <= -0.01 and max(tiny["lidar_fov_dynamic"], tiny["dynamic"]) <= 0.01:
        return "OGNI-DC at 8000 steps with the average next"
    return "no: the weight average is closed as a lever for lidar_fov"


def _weight_average_rows(runs_by_model: dict[str, tuple[str, tuple[str, str]]]) -> tuple[list[str], dict] | None:
    """The table rows of one round (None until every run and reference is scored) and each model's paired change."""
    rows, changes = [], {}
    for model, (name, references) in runs_by_model.items():
        runs = (name, f"{name}.seed1")
        averaged, raw = [_val3_score(r) for r in runs], [_val3_score(r, use_ema=False) for r in runs]
        if None in averaged + raw:  # (before scoring the references: none while a run trains)
            return None
        reference = [_val3_score(r) for r in references]
        if None in reference:
            return None
        averaged_mean, raw_mean, reference_mean = seed_mean(averaged), seed_mean(raw), seed_mean(reference)
        changes[model] = {r: averaged_mean[r] / raw_mean[r] - 1 for r in JUDGED}
        drift = " / ".join(f"{(raw_mean[r] / reference_mean[r] - 1) * 100:+.1f} %" for r in JUDGED)
        rows.append(f"| {model} | {name} | " + " | ".join(
            " / ".join(f"{s[r]:.0f}" for s in raw) + " → " + " / ".join(f"{s[r]:.0f}" for s in averaged)
            for r in JUDGED) + " | " + " / ".join(f"{changes[model][r] * 100:+.1f} %" for r in JUDGED)
            + f" | {drift} |")
    return rows, changes


def _weight_average_lines() -> list[str]:
    header = ["| model | run | " + " | ".join(JUDGED) + " | average against raw (" + " / ".join(JUDGED)
              + ") | raw against the references |", "|" + "---|" * (4 + len(JUDGED))]
    lines = []
    round23 = _weight_average_rows(WEIGHT_AVERAGE_RUNS[23])
    if round23:
        rows, changes = round23
        gap = (changes["eventdc-tiny"]["lidar_fov"] - changes["ognidc-cpu"]["lidar_fov"]) * 100
        lines += ["", "Round 23 (val3, 2000 steps, seeds 0 / 1): the debiased weight average (`train.ema_decay: 0.998`) "
                  "against each run's own raw final weights (`--no-ema`), RMSE in mm raw → averaged; the change of the "
                  "two-seed mean; and the raw weights' change against the references' runs trained without it (round "
                  "17's, OGNI-DC's), a check that today's code trains as theirs did.", "", *header, *rows, "",
                  f"eventdc-tiny's gain minus OGNI-DC's on lidar_fov: {gap:+.1f} points; rule: "
                  f"{weight_average_verdict(changes['eventdc-tiny'], changes['ognidc-cpu'])}."]
    round24 = _weight_average_rows(WEIGHT_AVERAGE_RUNS[24])
    if round24:
        rows, changes = round24
        lines += ["", "Round 24 (val3, 8000 steps, seeds 0 / 1): the same at the shipped pair's budget "
                  "(`train.ema_decay: 0.9995`), against each run's raw final weights, and the raw weights against the "
                  "shipped pair's runs.", "", *header, *rows, "",
                  f"Rule: {weight_average_8k_verdict(changes['eventdc-tiny'])}."]
    return lines


# Round 27: round 17's preset with L_deskew weighted 0.3 (rounds 6 and 26's lever, which bought lidar_fov at a cost on the
# moving objects) at the shipped pair's 8000 steps, judged on val3 against the issue's own targets: the runs of the pair
# shipped until round 27 (round 17's preset at 8000 steps) and OGNI-DC at 8000 steps (ognidc-cpu.steps8000: the 2-core AMD EPYC's
# retrains, the protocol's command).
ROUND27_RUNS = ("eventdc-tiny-deskew-rays-event-time-w03-8k", "eventdc-tiny-deskew-rays-event-time-w03-8k.seed1")
ROUND27_REFERENCES = {"the preset": ROUND17_8K_RUNS,
                      "OGNI-DC": ("ognidc-cpu.steps8000", "ognidc-cpu.steps8000.seed1")}


def deskew_weight_8k_verdict(candidate: dict[str, float], preset: dict[str, float], ognidc: dict[str, float]) -> str:
    """Round 27's rule on two-seed means (RMSE by region): adopt iff lidar_fov is at least 1.7 % below the preset's
    (half of val3's gap to OGNI-DC at 8000 steps, 3.4 %) and each moving region at least 10 % below OGNI-DC's (the
    issue's target)."""
    closes = round(candidate["lidar_fov"] / preset["lidar_fov"] - 1, 12) <= -0.017
    keeps = all(round(candidate[r] / ognidc[r] - 1, 12) <= -0.10 for r in ("lidar_fov_dynamic", "dynamic"))
    if closes and keeps:
        return "adopt: its no-events twin at 8000 steps next, then every test set once"
    return "no: round 27 is closed" + ("" if closes else ", lidar_fov gains under 1.7 %") + (
        "" if keeps else ", a moving region under 10 % ahead of OGNI-DC")


# Round 28's premise (no training): make demo's scene 3 is lost above the LiDAR, where every learned model takes a near
# van's top for background (nearest fill 432 mm there, the learned models 2976-3710). IP-Basic extends each column's
# highest return upwards. Applied by the motion fill's own blend (the moving probability, or the GT motion mask as the
# bound a trained blend could reach) where the fill's window has no point, to the shipped pair's design runs.
TOP_EXTENSION_RUNS = ROUND27_RUNS + ("eventdc-tiny-deskew-rays-no-events-w03-8k",
                                     "eventdc-tiny-deskew-rays-no-events-w03-8k.seed1")
TOP_EXTENSION_REACHES = (15, 31, 63)
TOP_EXTENSION_MODES = ("as is", "moving probability", "GT motion mask")


def topmost_point_below(sparse, reach: int, columns: int = 5):
    """Each pixel's nearest LiDAR point straight below it within ``reach`` rows (B×1×H×W, 0 = none; a point's own
    pixel is its own), then the closest of ``columns`` neighbouring columns': a doubling scan of shifted views, so
    ``reach`` is 2^k - 1."""
    import torch
    import torch.nn.functional as F

    from eventdc.models.propagation import closest_in_window

    if reach < 1 or (reach + 1) & reach:
        raise ValueError(f"reach must be 2^k - 1 rows, got {reach}")
    found, shift = sparse, 1
    while shift <= reach:
        found = torch.where(found > 0, found, F.pad(found[..., shift:, :], (0, 0, 0, shift)))
        shift *= 2
    return closest_in_window(found, columns)


def _top_extended(model, mode: str, reach: int):
    """``model`` (a motion-fill EventDC) as a module that blends each pixel whose motion-fill window has no point
    towards ``topmost_point_below`` its learned-deskewed points, by ``mode``'s weight (``TOP_EXTENSION_MODES``)."""
    from eventdc.models.propagation import closest_in_window

    window, scale = int(model.config.motion_fill), float(model.config.depth_scale)

    def forward(sample: dict) -> dict:
        kept = {}

        def keep(move, sparse, displacement):
            kept["sparse"] = move(sparse, displacement)
            return kept["sparse"]

        out = _forward_moving_points(model, sample, keep)
        if mode == "as is":
            return out
        sparse = kept["sparse"] * scale  # metres, as pred
        target = topmost_point_below(sparse, reach)
        weight = out["moving"] if mode == "moving probability" else (sample["motion"] > 0).to(sparse.dtype)
        weight = weight * ((closest_in_window(sparse, window) <= 0) & (target > 0)).to(sparse.dtype)
        return {**out, "pred": (1 - weight) * out["pred"] + weight * target}

    return _probe_module(model, forward)


def _top_extension_scores(method, ckpt: Path) -> dict:
    """RMSE in mm by region of ``_top_extended`` at every mode and reach (``as is`` once)."""
    from eventdc.pretrained import sha256_file
    from eventdc.runtime.scoring import evaluate

    items = _decoded_val3_with_motion(json.dumps(method.data_config, sort_keys=True))
    settings = [("as is", 0)] + [(m, r) for m in TOP_EXTENSION_MODES[1:] for r in TOP_EXTENSION_REACHES]
    result = {"sha256": sha256_file(ckpt)}
    for mode, reach in settings:
        scores = evaluate(_top_extended(method.model, mode, reach), items, batch_size=4, max_depth=MAX_DEPTH_M,
                          event_channels=method.event_channels, progress=False)
        result[f"{mode}, {reach} rows" if reach else mode] = {r: scores[r]["rmse_mm"] for r in REGIONS}
    return result


def top_extension_verdict(as_is: dict[str, float], bound: dict[str, float]) -> bool:
    """Round 28's gate (written before its table): train a candidate iff the GT-mask bound's two-seed mean is at least
    3 % below the preset's on both moving regions (rule (b)'s bar) and at most 1 % above it on lidar_fov."""
    moving = all(round(bound[r] / as_is[r] - 1, 12) <= -0.03 for r in ("lidar_fov_dynamic", "dynamic"))
    return moving and round(bound["lidar_fov"] / as_is["lidar_fov"] - 1, 12) <= 0.01


def _top_extension_lines() -> list[str]:
    """Round 28's premise table on val3 (nothing until the four runs are scored)."""
    results = [_val3_cached(run, "top-extension.val3", _top_extension_scores) for run in TOP_EXTENSION_RUNS]
    if None in results:
        return []
    settings = [k for k in results[0] if k != "sha256"]
    rows, means = [], []
    for name, pair in ((TOP_EXTENSION_RUNS[0], results[:2]), (TOP_EXTENSION_RUNS[2], results[2:])):
        mean = {s: seed_mean([res[s] for res in pair]) for s in settings}
        for s in settings:
            change = " / ".join(f"{(mean[s][r] / mean['as is'][r] - 1) * 100:+.1f} %" for r in JUDGED)
            rows.append(f"| {name} | {s} | " + " | ".join(" / ".join(f"{res[s][r]:.0f}" for res in pair)
                                                        for r in REGIONS) + f" | {change} |")
        means.append(mean)
    gate = any(top_extension_verdict(means[0]["as is"], means[0][s]) for s in settings if s.startswith("GT"))
    verdict_ = "train a candidate" if gate else "no: with the GT motion mask no reach passes; closed without training"
    return ["", "Round 28's premise (val3, the shipped pair's design runs at 8000 steps, seeds 0 / 1, not retrained): "
            "each pixel without a LiDAR point in its motion-fill window blended, by the moving probability or by the "
            "GT motion mask, towards the topmost point below it within the given rows (the closest of 5 columns), RMSE "
            "in mm and the two-seed mean's change (" + " / ".join(JUDGED) + "). The gate (written before its table): "
            "train a candidate iff with the GT mask both moving regions fall at least 3 % and lidar_fov rises at most "
            "1 %, for eventdc-tiny.", "",
            "| runs | blend | " + " | ".join(REGIONS) + " | change |", "|" + "---|" * (3 + len(REGIONS)), *rows, "",
            f"Gate: {verdict_}."]


def _round27_lines() -> list[str]:
    """Round 27's table on val3 (nothing until its runs and references are scored)."""
    runs = {"candidate": ROUND27_RUNS, **ROUND27_REFERENCES}
    scores = {label: [_val3_score(r) for r in pair] for label, pair in runs.items()}
    if any(None in pair for pair in scores.values()):
        return []
    mean = {label: seed_mean(pair) for label, pair in scores.items()}
    change = lambda a, b: " / ".join(f"{(mean[a][r] / mean[b][r] - 1) * 100:+.1f} %" for r in JUDGED)
    rows = [f"| {label} | {runs[label][0]} | " + " | ".join(" / ".join(f"{s[r]:.0f}" for s in pair) for r in REGIONS)
            + f" | {change(label, 'the preset')} | {change(label, 'OGNI-DC')} |" for label, pair in scores.items()]
    verdict_ = deskew_weight_8k_verdict(mean["candidate"], mean["the preset"], mean["OGNI-DC"])
    return ["", "Round 27 (val3, 8000 steps, seeds 0 / 1, GT to 80 m, final weights): round 17's preset with L_deskew "
            "weighted 0.3, against the preset at 8000 steps (the pair shipped until round 27) and OGNI-DC at 8000 steps, RMSE in "
            "mm and the two-seed mean's change (" + " / ".join(JUDGED) + "). The rule (written before its runs): adopt "
            "iff lidar_fov at least 1.7 % below the preset's and both moving regions at least 10 % below OGNI-DC's.", "",
            "| run | name | " + " | ".join(REGIONS) + " | against the preset | against OGNI-DC |",
            "|" + "---|" * (4 + len(REGIONS)), *rows, "", f"Rule: {verdict_}."]


# Round 19's probe: each moving-object pixel by how many rows it lies above its object's highest LiDAR point (the
# make-demo failure of 2026-12-24: a far object's top rows took the background's depth), inside lidar_fov and above it.
TOP_POINT_BANDS = {"at or below": (-10**6, 0), "1-2 rows above": (1, 2), "3-5 rows above": (3, 5),
                   "6-10 rows above": (6, 10), "more than 10 above": (11, 10**6)}
# Round 17's seed 0 (the preset's design run), its twin, the pair shipped from round 17 to 27 (8000 steps; cached
# scores, their weights are in git history) and round 27's design runs of the pair shipped since (seed 0).
TOP_POINT_RUNS = {"eventdc-tiny-deskew-rays-event-time": None, "eventdc-tiny-deskew-rays-no-events-rerun": None,
                  "round17-shipped eventdc-tiny": None, "round17-shipped eventdc-tiny-no-events": None,
                  "eventdc-tiny-deskew-rays-event-time-w03-8k": None, "eventdc-tiny-deskew-rays-no-events-w03-8k": None}


def _top_point_anatomy(run: str, pretrained: str | None = None) -> dict | None:
    """Round 19's probe on val3 (``_top_point_bands``), cached as ``RESULTS/RUN.top-point.val3.json``."""
    return _val3_cached(run, "top-point.val3", _top_point_bands, pretrained)


def _top_point_bands(method, ckpt: Path) -> dict:
    """The moving-object pixels (GT to 80 m) of each object with LiDAR points, by rows above the object's highest
    point (TOP_POINT_BANDS), in lidar_fov and above it: pixels, RMSE, share of the region's moving squared error
    and the mean of the model's moving-object probability."""
    import cv2
    import torch

    from eventdc.metrics import lidar_fov_mask
    from eventdc.pretrained import sha256_file
    from eventdc.runtime.scoring import quantize_depth

    model = method.model.eval()
    # At or below its highest point an object is inside lidar_fov (which starts at the image's highest point).
    keys = [(band, region) for band in TOP_POINT_BANDS for region in ("lidar_fov", "above lidar_fov")
            if (band, region) != ("at or below", "above lidar_fov")]
    sse, count, prob = dict.fromkeys(keys, 0.0), dict.fromkeys(keys, 0), dict.fromkeys(keys, 0.0)
    with torch.no_grad():
        for item in _decoded_val3(json.dumps(method.data_config, sort_keys=True)):
            out = model(_batch(item))
            pred = np.clip(quantize_depth(out["pred"][0, 0].numpy()), 1e-3, MAX_DEPTH_M)
            gt, sparse = item["gt"][0].numpy(), item["sparse"][0].numpy()
            moving = item["motion"][0].numpy() > 0
            valid = moving & (gt > 0) & (gt <= MAX_DEPTH_M)
            fov = lidar_fov_mask(sparse)
            fov = np.zeros_like(valid) if fov is None else fov
            moving_prob = out["moving"][0, 0].numpy() if "moving" in out else np.zeros_like(pred)
            path = VAL3_DATA / item["meta"]["sequence"] / "instance" / f"{item['meta']['index']:06d}.png"
            instance = cv2.imread(str(path), cv2.IMREAD_UNCHANGED).astype(np.int64)
            squared = ((pred - gt) * 1000.0) ** 2
            row = np.arange(gt.shape[0])[:, None]
            for i in np.unique(instance[valid]):
                point_rows = np.flatnonzero(((instance == i) & (sparse > 0)).any(1))
                if point_rows.size == 0:
                    continue
                above = point_rows[0] - row  # rows above the object's highest point (<= 0 at or below it)
                on = (instance == i) & valid
                for band, region in keys:
                    low, high = TOP_POINT_BANDS[band]
                    selected = on & (fov if region == "lidar_fov" else ~fov) & (above >= low) & (above <= high)
                    sse[(band, region)] += float(squared[selected].sum())
                    count[(band, region)] += int(selected.sum())
                    prob[(band, region)] += float(moving_prob[selected].sum())
    totals = {region: sum(v for (_, r), v in sse.items() if r == region) for region in ("lidar_fov", "above lidar_fov")}
    return {"sha256": sha256_file(ckpt), "bands": {
        f"{band}, {region}": {"pixels": count[(band, region)],
                               "rmse_mm": (sse[(band, region)] / max(count[(band, region)], 1)) ** 0.5,
                               "sse_share": sse[(band, region)] / max(totals[region], 1e-12),
                               "mean_moving_probability": prob[(band, region)] / max(count[(band, region)], 1)}
        for band, region in keys}}


def _top_point_lines() -> list[str]:
    results = {name: _top_point_anatomy(name, pretrained) for name, pretrained in TOP_POINT_RUNS.items()}
    results = {name: res for name, res in results.items() if res}
    if not results:
        return []
    lines = ["", "Round 19's probe (val3): the moving-object pixels of each object with LiDAR points, by rows above its "
             "highest point, in lidar_fov and above it: pixels / RMSE (mm) / share of the region's moving-object squared "
             "error / mean moving-object probability (the motion fill's blend).", "",
             "| run | " + " | ".join(next(iter(results.values()))["bands"]) + " |",
             "|" + "---|" * (1 + len(next(iter(results.values()))["bands"]))]
    for name, res in results.items():
        lines.append(f"| {name} ({res['sha256'][:8]}) | " + " | ".join(
            f"{b['pixels']} / {b['rmse_mm']:.0f} / {b['sse_share'] * 100:.1f} % / {b['mean_moving_probability']:.2f}"
            for b in res["bands"].values()) + " |")
    return lines


# Rounds 14 to 17: the deskew probe and the events' share on val3: each (model, no-events twin) pair trained alike
# (round 5's preset and its twin retrained on the code of 2026-12-23 and -24: nothing the preset computes changed).
VAL3_TWINS = (("eventdc-tiny-deskew-rays-rerun", "eventdc-tiny-deskew-rays-no-events-rerun"),
              ("eventdc-tiny-deskew-rays-rerun.seed1", "eventdc-tiny-deskew-rays-no-events-rerun.seed1"),
              ("eventdc-tiny-deskew-rays-integrate4-4k", "eventdc-tiny-deskew-rays-integrate4-no-events-4k"),
              ("eventdc-tiny-deskew-rays-integrate4-4k.seed1", "eventdc-tiny-deskew-rays-integrate4-no-events-4k.seed1"),
              ("eventdc-tiny-deskew-rays-w3", "eventdc-tiny-deskew-rays-w3-no-events"),
              ("eventdc-tiny-deskew-rays-w3.seed1", "eventdc-tiny-deskew-rays-w3-no-events.seed1"),
              ("eventdc-tiny-deskew-rays-w3-branch", "eventdc-tiny-deskew-rays-w3-branch-no-events"),
              ("eventdc-tiny-deskew-rays-w3-branch.seed1", "eventdc-tiny-deskew-rays-w3-branch-no-events.seed1"),
              # Rounds 16 and 17's twin is the preset's: without events neither motion cue is built.
              ("eventdc-tiny-deskew-rays-corr", "eventdc-tiny-deskew-rays-no-events-rerun"),
              ("eventdc-tiny-deskew-rays-corr.seed1", "eventdc-tiny-deskew-rays-no-events-rerun.seed1"),
              ("eventdc-tiny-deskew-rays-event-time", "eventdc-tiny-deskew-rays-no-events-rerun"),
              ("eventdc-tiny-deskew-rays-event-time.seed1", "eventdc-tiny-deskew-rays-no-events-rerun.seed1"),
              # Round 17's confirmation at 4000 steps against the preset's twin at 4000 steps on the same code.
              ("eventdc-tiny-deskew-rays-event-time-4k", "eventdc-tiny-deskew-rays-no-events-rerun-4k"),
              ("eventdc-tiny-deskew-rays-event-time-4k.seed1", "eventdc-tiny-deskew-rays-no-events-rerun-4k.seed1"),
              # Round 21's candidate against its own twin (the same change without events).
              ("eventdc-tiny-deskew-rays-event-time-ema2-integrate4", "eventdc-tiny-deskew-rays-ema2-integrate4-no-events"),
              ("eventdc-tiny-deskew-rays-event-time-ema2-integrate4.seed1",
               "eventdc-tiny-deskew-rays-ema2-integrate4-no-events.seed1"))
# The probe's runs (seed 0; ~2 min each alone): round 5's preset and its twin (both retrained on today's code),
# round 13's confirmation pair, rounds 14 to 17.
PROBE_RUNS = ("eventdc-tiny-deskew-rays-rerun", "eventdc-tiny-deskew-rays-no-events-rerun",
              "eventdc-tiny-deskew-rays-integrate4-4k", "eventdc-tiny-deskew-rays-integrate4-no-events-4k",
              "eventdc-tiny-deskew-rays-w3", "eventdc-tiny-deskew-rays-w3-branch", "eventdc-tiny-deskew-rays-corr",
              "eventdc-tiny-deskew-rays-event-time")
DISPLACEMENTS = ("zero", "learned", "engine's")
# Where the exact displacement pays: on the points inside the moving objects' image-instant masks, or on the
# rest (among them a moving object's trailing returns, which the sweep left outside its mask). Round 5's pair.
SPLIT_DISPLACEMENTS = ("engine's on moving points", "engine's on the others")
SPLIT_RUNS = ("eventdc-tiny-deskew-rays-rerun", "eventdc-tiny-deskew-rays-no-events-rerun")
# Which displacements pay (round 17's premise): the engine's displacement on the points it moves by |d| in [lo, hi)
# px only, the learned one elsewhere (all points, moving or not). Round 5's rerun, seed 0.
MAGNITUDE_DISPLACEMENTS = {"engine's where it is 0-2 px": (0.0, 2.0), "engine's where it is 2-4 px": (2.0, 4.0),
                           "engine's where it is 4-8 px": (4.0, 8.0), "engine's where it is 8 px or more": (8.0, np.inf)}
MAGNITUDE_RUNS = ("eventdc-tiny-deskew-rays-rerun",)
# What the points of moving objects in each displacement band are (val3's data, no model): how fast their surface
# moves in the image and how long before the image they were captured. The first band starts at 0.5 px: below it
# the rounding to a pixel moves nothing.
SPEED_BANDS = ((0.5, 2.0), (2.0, 4.0), (4.0, 8.0), (8.0, np.inf))
# A design that passed the rounds' rule at the common budget, confirmed at 4000 steps: its two seeds' mean against
# round 5's shipped eventdc-tiny (its preset at 4000 steps, seed 0: the only such checkpoint on the design machine)
# by the same rule, and against OGNI-DC's two seeds at the common budget.
CONFIRMATIONS = {17: ("eventdc-tiny-deskew-rays-event-time-4k", "eventdc-tiny-deskew-rays-event-time-4k.seed1")}


@functools.lru_cache(maxsize=1)
def _decoded_val3_with_motion(data_config: str) -> list[dict]:
    """val3 as ``_decoded_val3``, with each point's ``lidar_motion`` (evaluation otherwise drops it)."""
    from eventdc.config import DEFAULTS
    from eventdc.runtime.data import make_dataset

    data = {**DEFAULTS["data"], **json.loads(data_config), "root": str(VAL3_DATA)}
    dataset = make_dataset({**data, "options": {**(data.get("options") or {}), "lidar_motion": True}}, "val")
    return [dataset[i] for i in range(len(dataset))]


def _displaced(model, mode: str):
    """``model`` (a deskew EventDC) as a module whose residual head moves the points by zero, by its learned
    displacement or by the engine's (``sample["lidar_motion"]``), or by the engine's on the points of moving
    objects only (``SPLIT_DISPLACEMENTS``: inside the image-instant motion mask) or on the others only, or by
    the engine's where it is of a given length only (``MAGNITUDE_DISPLACEMENTS``), the learned one elsewhere:
    the probe replaces ``move_points``'s displacement argument, nothing else."""
    import torch

    def forward(sample: dict) -> dict:
        target, moving = sample.get("lidar_motion"), sample.get("motion")

        def moved(move, sparse, displacement):
            if mode == "zero":
                displacement = torch.zeros_like(displacement)
            elif mode == "engine's":
                displacement = target * (sparse > 0)
            elif mode in SPLIT_DISPLACEMENTS:
                inside = (moving > 0) if mode == SPLIT_DISPLACEMENTS[0] else (moving <= 0)
                displacement = torch.where(inside & (sparse > 0), target, displacement)
            elif mode in MAGNITUDE_DISPLACEMENTS:
                low, high = MAGNITUDE_DISPLACEMENTS[mode]
                length = torch.linalg.vector_norm(target, dim=1, keepdim=True)
                displacement = torch.where((length >= low) & (length < high) & (sparse > 0), target, displacement)
            return move(sparse, displacement)

        return _forward_moving_points(model, sample, moved)

    return _probe_module(model, forward)


def _probe_module(model, forward):
    """``forward(sample) -> outputs`` as a module that ``evaluate`` runs in ``model``'s place."""
    import torch

    class Probe(torch.nn.Module):
        size_multiple = getattr(model, "size_multiple", 32)

        def __init__(self):
            super().__init__()
            self.model = model

        def forward(self, sample: dict) -> dict:
            return forward(sample)

    return Probe()


def _forward_moving_points(model, sample: dict, moved) -> dict:
    """``model``'s outputs on ``sample`` (without its ``lidar_motion``, which evaluation never feeds) with the
    residual head's ``move_points(sparse, displacement)`` replaced by ``moved(move_points, sparse, displacement)``
    for this forward only."""
    import eventdc.models.heads as heads

    move = heads.move_points
    heads.move_points = lambda sparse, displacement: moved(move, sparse, displacement)
    try:
        return model({k: v for k, v in sample.items() if k != "lidar_motion"})
    finally:
        heads.move_points = move


def _val3_diagnosis(run: str, kind: str, compute) -> dict | None:
    """``compute(method, items)`` of a finished deskew run on val3 decoded with ``lidar_motion``, cached as
    ``RESULTS/RUN.KIND.json`` (``_diagnosis`` on the larger design split); None while it trains, without the
    data, or for a model without the deskew."""
    def deskew_only(method, ckpt: Path) -> dict | None:
        if not getattr(method.model.config, "deskew_max_px", 0):
            return None
        return compute(method, _decoded_val3_with_motion(json.dumps(method.data_config, sort_keys=True)))

    return _val3_cached(run, kind, deskew_only)


def _displaced_scores(method, items: list[dict], modes) -> dict:
    """RMSE in mm by region of ``method``'s model with each of ``_displaced``'s ``modes``."""
    from eventdc.runtime.scoring import evaluate

    return {mode: {r: m["rmse_mm"] for r, m in evaluate(_displaced(method.model, mode), items, batch_size=4,
                                                          max_depth=MAX_DEPTH_M, event_channels=method.event_channels,
                                                          progress=False).items() if r in REGIONS}
            for mode in modes}


def _deskew_probe(method, items: list[dict]) -> dict:
    """A deskew model on val3 with its points moved by zero, its learned displacement and the engine's (RMSE
    in mm by region), and how its displacement misses the engine's on the points of moving objects and the
    rest: end-point error, the zero predictor's, and the least-squares slope of the learned displacement on
    the engine's (1 = unbiased)."""
    import torch

    result = _displaced_scores(method, items, DISPLACEMENTS)
    sums = {region: np.zeros(5) for region in ("moving", "other")}  # error, zero's, <p, t>, <t, t>, points
    with torch.no_grad():
        for item in items:
            predicted = method.model(_batch(item))["lidar_displacement"][0]
            target, points, moving = item["lidar_motion"], item["sparse"][0] > 0, item["motion"][0] > 0
            for region, mask in (("moving", points & moving), ("other", points & ~moving)):
                p, t = predicted[:, mask], target[:, mask]
                sums[region] += [float(torch.linalg.vector_norm(p - t, dim=0).sum()),
                                 float(torch.linalg.vector_norm(t, dim=0).sum()), float((p * t).sum()),
                                 float((t * t).sum()), int(mask.sum())]
    result["displacement"] = {region: {"epe_px": e / n, "zero_predictor_px": z / n, "slope": pt / tt, "points": int(n)}
                              for region, (e, z, pt, tt, n) in sums.items()}
    return result


def _moving_point_speeds(method, items: list[dict]) -> dict:
    """For the points of moving objects (inside the image-instant motion mask) by the length of the engine's
    displacement (``SPEED_BANDS``, px): their count and the 10 / 50 / 90 % quantiles of their image speed
    (px per 10 ms: the displacement's length over the time from capture to the image) and of that time (ms)."""
    import torch

    lengths, times = [], []
    for item in items:
        points = (item["sparse"][0] > 0) & (item["motion"][0] > 0)
        lengths.append(torch.linalg.vector_norm(item["lidar_motion"], dim=0)[points])
        times.append(-item["sparse_time"][0][points])
    lengths, times = torch.cat(lengths).double(), torch.cat(times).double()
    quantiles = torch.tensor([0.1, 0.5, 0.9], dtype=torch.float64)
    result = {}
    for low, high in SPEED_BANDS:
        band = (lengths >= low) & (lengths < high) & (times > 0)
        of = lambda x: [float(q) for q in torch.quantile(x, quantiles)] if len(x) else None  # noqa: E731
        result[f"{low:g}-{high:g} px" if high < np.inf else f"{low:g} px or more"] = {
            "points": int(band.sum()), "speed_px_per_10ms": of(lengths[band] / times[band] * 0.01),
            "captured_ms_before": of(times[band] * 1000)}
    return result


def _speed_lines() -> list[str]:
    speeds = _val3_diagnosis(MAGNITUDE_RUNS[0], "moving-point-speeds-val3", _moving_point_speeds)
    if not speeds:
        return []
    return ["", f"Round 17's premise: the points of moving objects on {VAL3_DATA.name} by the length of the engine's "
            f"displacement (px; under 0.5 px the rounding to a pixel moves nothing): their count and the 10 / 50 / 90 % "
            f"quantiles of their image speed (px per 10 ms) and of the time from their capture to the image (ms).", "",
            "| displacement | points | speed (px / 10 ms) | captured before the image (ms) |", "|---|---|---|---|",
            *(f"| {band} | {v['points']} | " + " / ".join(f"{q:.2f}" for q in v["speed_px_per_10ms"]) + " | "
              + " / ".join(f"{q:.1f}" for q in v["captured_ms_before"]) + " |"
              for band, v in speeds.items() if v["points"])]


def _confirmation_rows() -> list[str]:
    """``CONFIRMATIONS``: each 4000-step pair's two-seed mean against the shipped eventdc-tiny (the rounds' rule)
    and against OGNI-DC's two-seed mean at the common budget, changes in % on ``JUDGED``."""
    shipped = _val3_score("round5-shipped eventdc-tiny", VAL3_REFERENCES["round5-shipped eventdc-tiny"])
    ognidc = [_val3_score(run, VAL3_REFERENCES[run]) for run in ("ognidc-cpu", "ognidc-cpu.seed1")]
    rows = []
    for round_, runs in CONFIRMATIONS.items():
        seeds = [_val3_score(run) for run in runs]
        if None in seeds or shipped is None or None in ognidc:
            continue
        mean, ognidc_mean = seed_mean(seeds), seed_mean(ognidc)
        change = {r: mean[r] / shipped[r] - 1 for r in REGIONS}
        to_ognidc = " / ".join(f"{(mean[r] / ognidc_mean[r] - 1) * 100:+.1f} %" for r in JUDGED)
        rows.append(f"| {round_} | {runs[0]} (two seeds) | " + " | ".join(f"{mean[r]:.0f}" for r in JUDGED)
                    + " | " + " / ".join(f"{change[r] * 100:+.1f} %" for r in JUDGED) + f" | {verdict(change)} | "
                    + to_ognidc + " |")
    return rows


def _probe_lines() -> list[str]:
    """Rounds 14 to 17's tables on val3: the deskew probe of ``PROBE_RUNS``, then the events' share per pair."""
    probes = {run: _val3_diagnosis(run, "deskew-probe-val3", _deskew_probe) for run in PROBE_RUNS}
    probes = {run: p for run, p in probes.items() if p}
    if not probes:
        return []
    lines = ["", f"Rounds 14 to 17: the deskew probe on the larger design split ({VAL3_DATA.name}; final weights, "
             f"GT to 80 m): each deskew run with its LiDAR points moved by zero (no deskew), by its learned displacement, and by the "
             f"engine's exact one (lidar_motion; nothing else changed, not retrained), RMSE in mm; and how its "
             f"displacement misses the engine's on the points of moving objects / the others: end-point error (px), "
             f"the zero predictor's, and the least-squares slope of the learned displacement on the engine's "
             f"(1 = unbiased, 0 = no deskew). For round 5's pair also the exact displacement on the points inside "
             f"the moving objects' masks at the image instant only, or on the others only (among them a moving "
             f"object's trailing returns), the learned one elsewhere; for its seed 0 also the exact displacement on "
             f"the points it moves by a given length only (moving or not), the learned one elsewhere.", "",
             "| run | displacement | " + " | ".join(REGIONS) + " | EPE / zero (moving) | slope (moving) | "
             "EPE / zero (others) | slope (others) |", "|" + "---|" * (6 + len(REGIONS))]
    for run, probe in probes.items():
        d = probe["displacement"]
        for mode in DISPLACEMENTS:
            cells = " | ".join(f"{probe[mode][r]:.0f}" for r in REGIONS)
            extra = " | ".join(f"{d[r]['epe_px']:.2f} / {d[r]['zero_predictor_px']:.2f} | {d[r]['slope']:.2f}"
                               for r in ("moving", "other")) if mode == "learned" else "| | |"
            lines.append(f"| {run} | {mode} | {cells} | {extra} |")
        split = _val3_diagnosis(run, "deskew-split-val3", lambda method, items: _displaced_scores(
            method, items, SPLIT_DISPLACEMENTS)) if run in SPLIT_RUNS else None
        for mode in SPLIT_DISPLACEMENTS if split else ():
            lines.append(f"| {run} | {mode} | " + " | ".join(f"{split[mode][r]:.0f}" for r in REGIONS) + " | | | | |")
        by_length = _val3_diagnosis(run, "deskew-magnitude-val3", lambda method, items: _displaced_scores(
            method, items, MAGNITUDE_DISPLACEMENTS)) if run in MAGNITUDE_RUNS else None
        for mode in MAGNITUDE_DISPLACEMENTS if by_length else ():
            lines.append(f"| {run} | {mode} | " + " | ".join(f"{by_length[mode][r]:.0f}" for r in REGIONS)
                         + " | | | | |")
    lines += ["", "The events' share on val3: each model against its no-events twin trained alike (same code, budget "
              "and seed), RMSE in mm and the events' gain, 1 - model / twin.", "",
              "| model | twin | " + " | ".join(f"{r}: model / twin / gain" for r in REGIONS) + " |",
              "|" + "---|" * (2 + len(REGIONS))]
    for model, twin in VAL3_TWINS:
        a, b = _val3_score(model), _val3_score(twin)
        if a and b:
            lines.append(f"| {model} | {twin} | " + " | ".join(
                f"{a[r]:.0f} / {b[r]:.0f} / {100 * (1 - a[r] / b[r]):+.1f} %" for r in REGIONS) + " |")
    return lines


# The references on the larger design split: round 5's preset retrained (rounds 6 to 17), round 17 (rounds 18 to
# 24, on the machine of those rounds), round 17 retrained on round 25's machine and code (rounds 25 and 26; round
# 26's candidate was trained at that code's commit, a06910e, so that the channels-last weights' float rounding stays
# out of the comparison).
VAL3_PRESETS = {"the rerun": RERUN_RUNS, "round 17": ROUND17_RUNS, "round 17's rerun": ROUND17_RERUN_RUNS}
VAL3_FIRST_ROUNDS = {"round 17": 18, "round 17's rerun": 25}
VAL3_LAST_ROUNDS = {"the rerun": 24, "round 17": 24}


def _val3_presets() -> dict[str, tuple[str, str]]:
    """``VAL3_PRESETS`` whose two runs are scored."""
    return {label: runs for label, runs in VAL3_PRESETS.items() if None not in map(_val3_score, runs)}


def _val3_rows(references: dict[str, tuple[str, str]]) -> list[str]:
    """Rounds 6 to LAST_ROUND on the larger design split against each scored reference (``_val3_presets()``), then
    OGNI-DC's seeds and the shipped models against the rerun's two-seed mean."""
    if "the rerun" not in references:
        return []
    rows = _rounds_rows(_val3_score, references, VAL3_FIRST_ROUNDS, VAL3_LAST_ROUNDS)
    if not rows:
        return []
    preset = [_val3_score(run) for run in RERUN_RUNS]
    mean_preset = seed_mean(preset)
    for name, pretrained in VAL3_REFERENCES.items():
        s = _val3_score(name, pretrained)
        if s:
            change = " / ".join(f"{(s[r] / mean_preset[r] - 1) * 100:+.1f} %" for r in JUDGED)
            rows.append(f"| - | {name} ({s['sha256'][:8]}) | " + " | ".join(f"{s[r]:.0f}" for r in REGIONS)
                        + f" | {change} | - |" + " - | - |" * (len(references) - 1))
    return rows


def _fill_quality() -> dict:
    """Round 6: val RMSE by region of the residual head's weight-free fills themselves (no network), cached
    as ``RESULTS/fills.json``: how far each start is from the GT before any correction."""
    from eventdc.metrics import MetricAccumulator, write_json
    from eventdc.models.propagation import FILLS, depth_fill
    from eventdc.runtime.scoring import quantize_depth

    cached = RESULTS / "fills.json"
    if cached.is_file():
        return json.loads(cached.read_text())
    accumulators = {kind: MetricAccumulator(max_depth=MAX_DEPTH_M) for kind in FILLS}
    for item in _decoded_val(str(DATA), json.dumps({})):
        sparse = item["sparse"][None]
        moving = item["motion"][0].numpy() > 0
        for kind, acc in accumulators.items():
            fill = depth_fill(sparse, kind)[0][0, 0].numpy()
            acc.add(quantize_depth(fill), item["gt"][0].numpy(), moving, quantize_depth(item["sparse"][0].numpy()))
    result = {kind: {r: acc.result()[r]["rmse_mm"] for r in REGIONS} for kind, acc in accumulators.items()}
    write_json(cached, result)
    return result


def _anatomy(method, items) -> dict:
    """Where a model's moving-object error is: the squared error on ``lidar_fov_dynamic`` (GT to 80 m,
    pooled over the val split) within 2 px of a misaligned point, 3-6 px from one, and farther; and
    how many misaligned points on moving objects lie behind / in front of their GT."""
    import torch
    import torch.nn.functional as F

    from eventdc.losses import misaligned_points
    from eventdc.metrics import lidar_fov_mask

    model = method.model.eval()
    bands = {"within 2 px": [0.0, 0], "3-6 px": [0.0, 0], "farther": [0.0, 0]}
    behind = in_front = 0
    with torch.no_grad():
        for item in items():
            gt, sparse, moving = item["gt"], item["sparse"], item["motion"] > 0
            fov = lidar_fov_mask(sparse[0].numpy())
            if fov is None:
                continue
            pred = model(_batch(item))["pred"][0]
            region = moving & (gt > 0) & (gt <= MAX_DEPTH_M) & torch.from_numpy(fov)[None]
            off = misaligned_points(sparse, gt)
            near2 = F.max_pool2d(off.float()[None], 5, 1, 2)[0] > 0
            near6 = F.max_pool2d(off.float()[None], 13, 1, 6)[0] > 0
            err2 = (pred - gt) ** 2
            for name, sel in (("within 2 px", region & near2), ("3-6 px", region & near6 & ~near2),
                              ("farther", region & ~near6)):
                bands[name][0] += float(err2[sel].sum())
                bands[name][1] += int(sel.sum())
            behind += int((off & moving & (sparse > gt)).sum())
            in_front += int((off & moving & (sparse < gt)).sum())
    total_sse, total_px = sum(v[0] for v in bands.values()), sum(v[1] for v in bands.values())
    return {"bands": {k: {"pixel_share": n / max(1, total_px), "sse_share": e / max(1e-12, total_sse),
                          "rmse_mm": 1000 * float(np.sqrt(e / max(1, n)))} for k, (e, n) in bands.items()},
            "misaligned_moving_behind": behind, "misaligned_moving_in_front": in_front}


def _rounds_lines() -> list[str]:
    """The rounds 6 to LAST_ROUND tables: the candidates against round 5's references on the val split, then on
    val3."""
    against = lambda label: f" against {label} (" + " / ".join(JUDGED) + ") | rule"
    references = {"the 2026-12-17 runs": PRESET_RUNS, "the rerun": RERUN_RUNS}
    lines = ["", f"Rounds 6 to {LAST_ROUND}: candidates (one change each; round 11 is rounds 9 and 10 together, round "
             "15 is round 14 with one more, rounds 18 to 20 and 22 are round 17 with one change, round 21 is round 19's "
             "first with round 13's, round 25 is round 17 with round 13's, round 26 is round 25 with round 6's "
             "lighter deskew loss) against round 5's preset, val RMSE in mm "
             "of seeds 0 / 1 (2000 steps) and the change of their mean against the preset's "
             "two runs: those of 2026-12-17 (the rule's reference when rounds 6 to 11 were judged) and the rerun of "
             "the same config and seeds on the candidates' code (2026-12-23). The rule: adopt if (a) better on "
             "lidar_fov and at most 1 % worse on lidar_fov_dynamic and dynamic, or (b) at least 3 % better on both "
             "and at most 1 % worse on lidar_fov.", "",
             "| round | run | " + " | ".join(REGIONS) + " |" + " |".join(map(against, references)) + " |",
             "|" + "---|" * (2 + len(REGIONS) + 2 * len(references)), *_rounds_rows(_val_score, references)]
    val3_references = _val3_presets()
    val3 = _val3_rows(val3_references)
    if val3:
        lines += ["", f"Rounds 6 to {LAST_ROUND} on the larger design split ({VAL3_DATA.name}: `python benchmarks/design.py data`, "
                  f"80 sequences x 10 frames of seed 3, all val; GT to 80 m, final weights): RMSE in mm of each "
                  f"seed, the mean's change against the rerun preset's (the reference of rounds 6 to 17), round "
                  f"17's (the preset since 2026-12-24, the reference of rounds 18 to 22) and round 17's rerun (its "
                  f"config again on round 25's machine, a 2-core AMD EPYC, and code: rounds 25 and 26's reference), and the "
                  f"same rule (rounds 19, 20 "
                  f"and 22, for the latency: at most 1 % worse on each of the three); the last rows, "
                  f"each a single run, against the rerun preset's two-seed mean.", "",
                  "| round | run | " + " | ".join(REGIONS) + " |" + " |".join(map(against, val3_references)) + " |",
                  "|" + "---|" * (2 + len(REGIONS) + 2 * len(val3_references)), *val3]
    confirmations = _confirmation_rows()
    if confirmations:
        lines += ["", "Confirmations at 4000 steps on the larger design split: the two seeds' mean RMSE in mm, its "
                  "change against round 5's shipped eventdc-tiny (its preset at 4000 steps, seed 0) and the rounds' "
                  "rule, and its change against OGNI-DC's two seeds at the common budget.", "",
                  "| round | run | " + " | ".join(JUDGED)
                  + " | against round 5's shipped eventdc-tiny | rule | against OGNI-DC |",
                  "|" + "---|" * (5 + len(JUDGED)), *confirmations]
    return (lines + _probe_lines() + _top_point_lines() + _speed_lines() + _weight_average_lines()
            + _round27_lines() + _top_extension_lines())


def cmd_report(args) -> None:
    import torch

    from eventdc.io import write_text
    from eventdc.runtime.device import cpu_name

    torch.set_num_threads(1)
    stamp = f"{cpu_name()}, {datetime.date.today().isoformat()}"
    if args.rounds_only:  # the rounds' tables alone, without the diagnoses of new runs
        text = "\n".join([f"Design rounds 6 to {LAST_REPORTED_ROUND}: `python benchmarks/design.py report --rounds-only`, {stamp}.",
                          *_rounds_lines()]) + "\n"
        write_text(RUNS / "rounds.md", text)
        print(text)
        return
    for own in RUNS.glob("*/val_history.json"):  # kept, so that the report rebuilds on a clone; not while training
        if _checkpoint(own.parent.name) is not None:
            write_text(RESULTS / f"{own.parent.name}.val_history.json", own.read_text())
    design = sorted(p.name[:-len(".val_history.json")] for p in RESULTS.glob("*.val_history.json"))
    design = [run for run in design if run not in REFERENCES]
    runs = [*REFERENCES, *design]
    lines = [f"Design rounds 2 to 15 (cpu-bench v2's val split, GT to 80 m, final weights): `python benchmarks/design.py "
             f"report`, {stamp}. RMSE in mm; the first {len(REFERENCES)} rows are cpu-bench runs (eventdc-tiny-v2: "
             f"eventdc-tiny before round 3; eventdc-tiny-motion-last is round 3's preset, eventdc-tiny-deskew-rays "
             f"round 5's, today's). The `-ambiguous` runs (round 4's "
             f"pilot) are trained and scored on their own data: the same val scenes with pedestrians standing and "
             f"vehicles stopped; so are the `-night` runs (round 5's pilot: other scenes of the same sequences, "
             f"all at night).", "",
             "| run | steps | " + " | ".join(REGIONS) + " |", "|" + "---|" * (2 + len(REGIONS))]
    for run in runs:
        history = _history(run)
        if history and (_checkpoint(run) or not (RUNS / run).is_dir()):
            last = history[-1]
            lines.append(f"| {run} | {last['step']} | " + " | ".join(
                f"{last[f'{r}/rmse_mm']:.0f}" for r in REGIONS) + " |")
    lines += ["", "How well a model's per-point score finds the misaligned LiDAR points (off the GT by more than "
              "max(0.5 m, 5 %)): ROC AUC (0.5 = chance) and the mean score on misaligned / aligned points. The "
              "score is the gate's misalignment probability, else 1 - the residual head's LiDAR trust.", "",
              "| run | score | AUC moving | AUC static | moving: misaligned / aligned | static: misaligned / aligned |",
              "|---|---|---|---|---|---|"]
    diagnosed = [*DIAGNOSED, *design]
    for run in diagnosed:
        det = _diagnosis(run, "detector", _detector)
        if det:
            mv, st = det["moving"], det["static"]
            lines.append(f"| {run} | {det['score']} | {mv['auc']:.3f} | {st['auc']:.3f} | "
                         f"{mv['mean_score_misaligned']:.2f} / {mv['mean_score_aligned']:.2f} | "
                         f"{st['mean_score_misaligned']:.2f} / {st['mean_score_aligned']:.2f} |")
    anatomy = {run: _diagnosis(run, "anatomy", _anatomy) for run in diagnosed}
    anatomy = {k: v for k, v in anatomy.items() if v}
    if anatomy:
        first = next(iter(anatomy.values()))
        lines += ["", "Where the moving-object error is: the squared error on lidar_fov_dynamic (pooled over the val "
                  "split) by distance to the nearest misaligned LiDAR point. Share of the pixels / share of the "
                  "squared error / RMSE (mm) in each band. Of the misaligned points on moving objects, "
                  f"{first['misaligned_moving_behind']} lie behind their GT (a background return on the object) and "
                  f"{first['misaligned_moving_in_front']} in front of it.", "",
                  "| run | within 2 px | 3-6 px | farther |", "|---|---|---|---|"]
        for run, res in anatomy.items():
            cells = [f"{b['pixel_share'] * 100:.0f} % / {b['sse_share'] * 100:.0f} % / {b['rmse_mm']:.0f}"
                     for b in res["bands"].values()]
            lines.append(f"| {run} | " + " | ".join(cells) + " |")
    oracle = _diagnosis("eventdc-tiny-v2", "oracle", _selection_oracle)
    if oracle:
        lines += ["", "Round 3. What a perfect motion mask would give: eventdc-tiny-v2 (seed 0) with, on the "
                  "GT moving pixels only, IP-Basic's fill or the closest point of each pixel's 5x5 window instead of "
                  "its prediction. Val RMSE in mm.", "",
                  "| prediction | " + " | ".join(REGIONS) + " |", "|" + "---|" * (1 + len(REGIONS))]
        for name, row in oracle.items():
            lines.append(f"| {name} | " + " | ".join(f"{row[r]:.0f}" for r in REGIONS) + " |")
    movers = {run: _diagnosis(run, "moving", _moving_detector) for run in design}
    movers = {k: v for k, v in movers.items() if v}
    if movers:
        lines += ["", "How well a motion-fill model's per-pixel moving-object probability finds the moving objects "
                  "(the motion masks; pixels with GT): ROC AUC and its mean on moving / static pixels.", "",
                  "| run | AUC | moving pixels | mean on moving / static |", "|---|---|---|---|"]
        for run, res in movers.items():
            lines.append(f"| {run} | {res['auc']:.3f} | {res['moving_share'] * 100:.1f} % | "
                         f"{res['mean_moving']:.2f} / {res['mean_static']:.2f} |")
    variants_auc = _diagnosis(ROUND4_DIAGNOSED, "moving-variants", _moving_detector_on_variants)
    twin_auc = _diagnosis(f"{ROUND4_DIAGNOSED}-no-events", "moving-variants", _moving_detector_on_variants)
    if variants_auc and twin_auc:
        columns = list(variants_auc)
        lines += ["", f"Round 4. Where the moving objects are seen: the moving-object probability's ROC AUC for "
                  f"{ROUND4_DIAGNOSED} and its no-events twin on the val scenes as recorded, with an aligned LiDAR "
                  "(every return at the image's instant: no sweep shift on moving objects) and without blur "
                  "(`python benchmarks/design.py data` makes both).", "",
                  "| run | " + " | ".join(columns) + " |", "|" + "---|" * (1 + len(columns))]
        for run, res in ((ROUND4_DIAGNOSED, variants_auc), (f"{ROUND4_DIAGNOSED}-no-events", twin_auc)):
            lines.append(f"| {run} | " + " | ".join(f"{res[c]['auc']:.3f}" for c in columns) + " |")
    users = {run: _diagnosis(run, "road-users", _road_user_detector)
             for run in (ROUND4_DIAGNOSED, f"{ROUND4_DIAGNOSED}-no-events", *ROUND4_SEED1)}
    pilot = {run: _diagnosis(run, "road-users", lambda m, items: _road_user_detector(m, items, AMBIGUOUS_DATA))
             for run in PILOT}
    users.update({k: v for k, v in pilot.items() if v})
    if all(users.values()):
        lines += ["", "Round 4. Walking or standing: the moving-object probability by class of road user, on val "
                  "scenes where some stand still: for the runs trained on cpu-bench, the val scenes with "
                  "pedestrians standing where others walk (`standing_pedestrians_per_100m=12`; in their training "
                  "every pedestrian walks); for the pilot runs (`-ambiguous`), their own val scenes (also half the "
                  "oncoming vehicles stopped in their lane). Mean on pixels with GT of each class, and the ROC AUC "
                  "of the moving class against the still one.", "",
                  "| run | " + " | ".join(f"mean on {k}" for k in ROAD_USERS) + " | " + " | ".join(USER_AUCS) + " |",
                  "|" + "---|" * (1 + len(ROAD_USERS) + len(USER_AUCS))]
        for run, res in users.items():
            lines.append(f"| {run} | " + " | ".join(f"{res[f'mean on {k}']:.2f}" for k in ROAD_USERS) + " | "
                         + " | ".join(f"{res[k]:.3f}" for k in USER_AUCS) + " |")
    windows = _diagnosis(ROUND4_DIAGNOSED, "window-oracle", _window_oracle)
    if windows:
        lines += ["", f"Round 4. The window oracle: {ROUND4_DIAGNOSED} with, on the GT moving pixels only, the "
                  "closest point of a k×k window, the best window per pixel or per moving object (a connected "
                  "component of the motion mask). Val RMSE in mm.", "",
                  "| prediction | " + " | ".join(REGIONS) + " |", "|" + "---|" * (1 + len(REGIONS))]
        for name, row in windows.items():
            lines.append(f"| {name} | " + " | ".join(f"{row[r]:.0f}" for r in REGIONS) + " |")
    lighting = {name: _shipped_diagnosis(name, "by-lighting", _by_lighting) for name in SHIPPED}
    lines += ["", "Round 5. By lighting: eventdc-tiny and its no-events twin as shipped after round 3 (cpu-bench's seed-0 runs) "
              "on the val scenes of each lighting (day: 8 ms exposure; dusk: 16 ms; night: 25 ms, dim, more "
              "event noise). Val RMSE in mm; the events' gain is 1 - eventdc-tiny / twin.", "",
              "| lighting | scenes | " + " | ".join(f"{r}: tiny / twin / gain" for r in REGIONS) + " |",
              "|" + "---|" * (2 + len(REGIONS))]
    tiny, twin = (lighting[name] for name in SHIPPED)
    for light in tiny:
        lines.append(f"| {light} | {tiny[light]['scenes']} | " + " | ".join(
            f"{tiny[light][r]:.0f} / {twin[light][r]:.0f} / {100 * (1 - tiny[light][r] / twin[light][r]):+.1f} %"
            for r in REGIONS) + " |")
    epe = {run: _diagnosis(run, "deskew-epe", _deskew_epe) for run in design}
    epe = {k: v for k, v in epe.items() if v}
    if epe:
        lines += ["", "Round 5. The learned deskew: each deskew run's end-point error (px) of its LiDAR points' image "
                  "motion on the val split against the engine's lidar_motion, beside the zero predictor's (no "
                  "deskew), on the points of moving objects and on the rest.", "",
                  "| run | moving: EPE / zero | other points: EPE / zero |", "|---|---|---|"]
        for run, res in epe.items():
            lines.append(f"| {run} | " + " | ".join(f"{res[r]['epe_px']:.2f} / {res[r]['zero_predictor_px']:.2f}"
                                                    for r in ("moving", "static")) + " |")
    oracle = {name: _shipped_diagnosis(name, "deskew-oracle", _deskew_oracle) for name in SHIPPED}
    lines += ["", "Round 5. The deskew oracle: eventdc-tiny and its twin as shipped after round 3 (not retrained) on the val "
              "scenes with the LiDAR as recorded and deskewed by the engine's ground truth (every return moved "
              "to where its surface point is at the image instant, with that instant's depth or its measured "
              "one; the same z-buffer). Val RMSE in mm.", "",
              "| run | LiDAR | " + " | ".join(REGIONS) + " |", "|" + "---|" * (2 + len(REGIONS))]
    for name, res in oracle.items():
        for variant in ("as recorded", "deskewed (measured depth)", "deskewed (true depth)"):
            lines.append(f"| {name} | {variant} | " + " | ".join(f"{res[variant][r]:.0f}" for r in REGIONS) + " |")
    sweeps = {run: _diagnosis(run, "gates", _gate_sweep) for run in design}
    sweeps = {k: v for k, v in sweeps.items() if v}
    if sweeps:
        lines += ["", "Gated models at other gates (a point is dropped when its misalignment probability exceeds "
                  "the gate; 0.999 drops almost none). Val RMSE in mm.", "",
                  "| run | gate | " + " | ".join(REGIONS) + " |", "|" + "---|" * (2 + len(REGIONS))]
        for run, sweep in sweeps.items():
            for gate in GATES:
                row = sweep[f"{gate:g}"]
                mark = " (trained)" if gate == sweep["trained_gate"] else ""
                lines.append(f"| {run} | {gate:g}{mark} | " + " | ".join(f"{row[r]:.0f}" for r in REGIONS) + " |")
    if DATA.is_dir() or (RESULTS / "fills.json").is_file():
        fills = _fill_quality()
        lines += ["", "Round 6. The residual head's weight-free fills alone (`fill`: each 2x2 cell's closest point, or "
                  "the mean inverse depth of its points), as predictions: the start the correction works from. Val "
                  "RMSE in mm.", "", "| fill | " + " | ".join(REGIONS) + " |", "|" + "---|" * (1 + len(REGIONS))]
        for kind, row in fills.items():
            lines.append(f"| {kind} | " + " | ".join(f"{row[r]:.0f}" for r in REGIONS) + " |")
    if DATA.is_dir() or all((RESULTS / f"shipped-{n}.fov-anatomy.json").is_file() for n in FOV_DIAGNOSED):
        fov = {name: _fov_anatomy(name) for name in FOV_DIAGNOSED}
        lines += ["", "Round 6. Where the LiDAR sees, which pixels cost: the static pixels of lidar_fov on the val split by "
                  "their distance to the nearest LiDAR point, for the shipped weights (sha256 prefix): share of the "
                  "pixels / share of the squared error / RMSE (mm).", "",
                  "| model | static lidar_fov RMSE | " + " | ".join(FOV_BANDS) + " |", "|" + "---|" * (2 + len(FOV_BANDS))]
        for name, res in fov.items():
            cells = [f"{b['pixel_share'] * 100:.1f} % / {b['sse_share'] * 100:.1f} % / {b['rmse_mm']:.0f}"
                     for b in res["bands"].values()]
            lines.append(f"| {name} ({res['sha256'][:8]}) | {res['static_rmse_mm']:.0f} | " + " | ".join(cells) + " |")
    lines += _rounds_lines()
    if DATA.is_dir() or all((RESULTS / f"shipped-{n}.far-pixels.json").is_file() for n in FOV_DIAGNOSED):
        far = {name: _far_pixels(name) for name in FOV_DIAGNOSED}
        lines += ["", f"Round 9. The static lidar_fov pixels farther than 3 px from any LiDAR point (val split, shipped "
                  f"weights): their RMSE and mean error (bias), the share of them (pixels / squared error) within "
                  f"{FAR_ROWS} rows of the top of lidar_fov, and the share off by more than "
                  + ", ".join(f"{t:g}" for t in FAR_ERRORS_M) + " m.", "",
                  f"| model | RMSE (mm) | bias (mm) | top {FAR_ROWS} rows | "
                  + " | ".join(f"error > {t:g} m" for t in FAR_ERRORS_M) + " |", "|" + "---|" * (4 + len(FAR_ERRORS_M))]
        for name, res in far.items():
            cells = [f"{e['pixel_share'] * 100:.1f} % / {e['sse_share'] * 100:.0f} %" for e in res["errors"].values()]
            lines.append(f"| {name} ({res['sha256'][:8]}) | {res['rmse_mm']:.0f} | {res['bias_mm']:+.0f} | "
                         f"{res['top_pixel_share'] * 100:.0f} % / {res['top_sse_share'] * 100:.0f} % | "
                         + " | ".join(cells) + " |")
    text = "\n".join(lines) + "\n"
    write_text(RUNS / "report.md", text)
    print(text)


def main(argv: list[str] | None = None) -> None:
    from pilot import suite_main

    suite_main(argv, __doc__, CONFIGS, {"data": cmd_data, "train": cmd_train, "report": cmd_report}, rounds_only=True)


if __name__ == "__main__":
    main()
