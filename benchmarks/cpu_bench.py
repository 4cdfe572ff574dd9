"""The CPU benchmark ``cpu-bench`` v2 (docs/benchmark.md): data, training, evaluation, tables, figure.

    python benchmarks/cpu_bench.py data              # fullsyn-cpu v2 seed 0, its test scenes without blur,
                                                     # and fresh-seed test sets (seeds 7, 11, 13, 17, 19)
    python benchmarks/cpu_bench.py train --jobs 2    # every method, the common budget (configs/cpu-bench/)
    python benchmarks/cpu_bench.py train --only eventdc-tiny --steps 8000 --seed 1   # a convergence run
    python benchmarks/cpu_bench.py eval --jobs 2     # every test set; 80 m cap (headline) and full frame
    python benchmarks/cpu_bench.py report            # tables (+ latency) -> runs/cpu-bench/report.md
    python benchmarks/cpu_bench.py figure            # moving objects panel -> docs/img/cpu_bench_dynamic.png
    python benchmarks/cpu_bench.py ship              # eventdc-tiny, its no-events twin, the best baselines
    python benchmarks/cpu_bench.py paired --a eventdc-tiny --b ognidc-cpu.steps8000   # a change, with its
                                                     # 95 % interval over the test sets' sequences
    python benchmarks/cpu_bench.py val-margins       # the twin's validation margin, checkpoint by checkpoint

A run is a method at a budget: ``--steps`` (default: the protocol's) and ``--seed`` (default 0) name
its folder, ``runs/cpu-bench/METHOD[.stepsN][.seedS]``. Methods are scored with their final
weights (``last.pt``), not the best validation step: validation only shows convergence.
Every step resumes: finished runs are skipped, and so are result files not older than their run's
last.pt (a retrained or copied-in run is scored again); killed runs continue from last.pt.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs" / "cpu-bench"
RUNS = ROOT / "runs" / "cpu-bench"
# Scores and validation histories are small and committed (runs/ is not): the report is rebuilt from them.
RESULTS = ROOT / "benchmarks" / "results" / "cpu-bench"
DATA = {"blur": ROOT / "data" / "cpu-bench" / "fullsyn-cpu", "no-blur": ROOT / "data" / "cpu-bench" / "fullsyn-cpu-noblur",
        "fresh": ROOT / "data" / "cpu-bench" / "fullsyn-cpu-fresh",
        "fresh-11": ROOT / "data" / "cpu-bench" / "fullsyn-cpu-fresh11",
        "fresh-13": ROOT / "data" / "cpu-bench" / "fullsyn-cpu-fresh13",
        "fresh-17": ROOT / "data" / "cpu-bench" / "fullsyn-cpu-fresh17",
        "fresh-19": ROOT / "data" / "cpu-bench" / "fullsyn-cpu-fresh19"}
# The dataset: 300 sequences x 10 frames of seed 0 (240 train, 20 val, the last 40 test), the 40 test
# sequences rendered again without any blur (same events, LiDAR and GT), 40 test sequences of seed 7,
# generated after design round 3 froze that eventdc-tiny, 40 of seed 11, generated after design
# round 5 froze its preset, 40 of seed 13, generated after design round 17 froze its preset, and 120 of
# seed 17, generated after design round 26 (three times fresh-13, whose 40 sequences could not decide
# eventdc-tiny against OGNI-DC on lidar_fov), and 120 of seed 19, generated after design round 27 froze today's
# (docs/benchmark.md). No fresh set chose a design; round 27's rule weighed the sizes of fresh-13 and -17's lidar_fov
# gaps in choosing which target to trade, so seed 19's set is the one that judges it.
SYNTH = {
    "blur": ["--seed", "0", "--sequences", "300", "--val-sequences", "20", "--test-sequences", "40"],
    "no-blur": ["--seed", "0", "--first-sequence", "260", "--sequences", "40", "--val-sequences", "0",
                "--test-sequences", "40", "motion_blur=false", "radial_blur_strength=0"],
    "fresh": ["--seed", "7", "--sequences", "40", "--val-sequences", "0", "--test-sequences", "40"],
    "fresh-11": ["--seed", "11", "--sequences", "40", "--val-sequences", "0", "--test-sequences", "40"],
    "fresh-13": ["--seed", "13", "--sequences", "40", "--val-sequences", "0", "--test-sequences", "40"],
    "fresh-17": ["--seed", "17", "--sequences", "120", "--val-sequences", "0", "--test-sequences", "120"],
    "fresh-19": ["--seed", "19", "--sequences", "120", "--val-sequences", "0", "--test-sequences", "120"],
}
TITLES = {"blur": "motion and zoom blur", "no-blur": "the same scenes without blur",
          "fresh": "a fresh seed of scenes (seed 7, generated after design round 3, never tuned on)",
          "fresh-11": "a fresh seed of scenes (seed 11, generated after design round 5 froze eventdc-tiny)",
          "fresh-13": "a fresh seed of scenes (seed 13, generated after design round 17 froze eventdc-tiny)",
          "fresh-17": "a larger fresh seed of scenes (seed 17, 120 sequences, generated after design round 26)",
          "fresh-19": "a larger fresh seed of scenes (seed 19, 120 sequences, generated after design round 27)"}
TEST_SETS = tuple(DATA)
# Evaluation caps: the headline scores depth to KITTI's 80 m; "full" is the whole frame to 200 m.
CAPS = {"80m": 80.0, "full": None}
# Relative cost of one training step (measured once on this machine, v1 models), only to start the longest first.
TRAINED = {
    "eventdc-tiny": 1.0, "eventdc-small": 1.5, "eventdc-tiny-no-events": 0.7, "eventdc-tiny-no-ema": 0.8,
    "eventdc-tiny-no-ldf": 0.8, "eventdc-tiny-early-fusion": 0.6, "eventdc-tiny-paper-head": 0.9,
    "s2d-cpu": 1.7, "cspn-cpu": 2.9, "nlspn-cpu": 5.2, "dyspn-cpu": 3.5, "fusionnet-cpu": 3.2, "rignet-cpu": 2.9,
    "ognidc-cpu": 2.9, "lpnet-cpu": 5.3, "signet-cpu": 3.2,
}
NON_LEARNED = ("ipbasic-extrapolate", "linear", "nearest")
EVENTDC = ("eventdc-tiny", "eventdc-small")
ABLATIONS = ("eventdc-tiny", "eventdc-tiny-no-events", "eventdc-tiny-no-ema", "eventdc-tiny-no-ldf",
             "eventdc-tiny-paper-head", "eventdc-tiny-early-fusion")
EVENTDC_CLI = [sys.executable, "-m", "eventdc"]


def _log(msg: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", flush=True)


def _positive(text: str) -> int:
    value = int(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text}")
    return value


def _non_negative(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def cmd_data(args) -> None:
    for name, extra in SYNTH.items():
        cmd = EVENTDC_CLI + ["synth", "--preset", "fullsyn-cpu", "--out", str(DATA[name]), "--frames-per-seq", "10",
                             "--workers", str(args.workers), *extra]
        _log(" ".join(cmd[2:]))
        subprocess.run(cmd, check=True)


def protocol_steps(method: str) -> int:
    from eventdc.config import load_config

    return int(load_config(CONFIGS / f"{method}.yaml")["train"]["steps"])


def run_name(method: str, steps: int | None = None, seed: int = 0) -> str:
    """``METHOD`` at the common budget and seed 0, else ``METHOD.stepsN`` / ``.seedS`` suffixes."""
    name = method
    if steps is not None and steps != protocol_steps(method):
        name += f".steps{steps}"
    if seed:
        name += f".seed{seed}"
    return name


def run_steps(run: str) -> int:
    """The steps a run trains for: its ``.stepsN`` suffix, else the protocol's."""
    for part in run.split(".")[1:]:
        if part.startswith("steps"):
            return int(part[len("steps"):])
    return protocol_steps(method_of(run))


def _finished_step(run: str) -> int:
    from eventdc.checkpoint import load_checkpoint

    last = RUNS / run / "checkpoints" / "last.pt"
    return int(load_checkpoint(last)["step"]) if last.is_file() else 0


def finished(run: str) -> bool:
    """Whether ``run``'s last.pt is its final weights, not a checkpoint of a run still training (or absent)."""
    return _finished_step(run) >= run_steps(run)


def _train_one(item: tuple[str, int | None, int]) -> str:
    method, steps, seed = item
    run, steps = run_name(method, steps, seed), steps or protocol_steps(method)
    done = _finished_step(run)
    if done >= steps:
        return f"{run}: finished earlier ({done} steps)"
    (RUNS / run).mkdir(parents=True, exist_ok=True)
    cmd = EVENTDC_CLI + ["train", "--config", str(CONFIGS / f"{method}.yaml"), "--no-progress",
                         f"train.steps={steps}", f"seed={seed}", f"out_dir={(RUNS / run).relative_to(ROOT)}",
                         f"name=cpu-bench-{run}"]
    if done:
        cmd.append("--resume")
    _log(f"{run}: {'resuming at step ' + str(done) if done else 'starting'}")
    start = time.time()
    with open(RUNS / run / "train.log", "a") as log:
        code = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, cwd=ROOT).returncode
    if code:
        raise SystemExit(f"{run}: training failed (exit {code}); see {RUNS / run / 'train.log'}")
    return f"{run}: trained in {(time.time() - start) / 60:.1f} min"


def _pool(jobs: int, work, items) -> None:
    with ThreadPoolExecutor(jobs) as pool:  # each item is its own process; threads only wait
        for message in pool.map(work, items):
            _log(message)


def cmd_train(args) -> None:
    methods = args.only or sorted(TRAINED, key=TRAINED.get, reverse=True)
    _pool(args.jobs, _train_one, [(m, args.steps, args.seed) for m in methods])


def checkpoint_of(run: str) -> Path:
    """The final weights of a run (validation picks nothing: see the module docstring)."""
    return RUNS / run / "checkpoints" / "last.pt"


def method_of(run: str) -> str:
    return run.split(".")[0]


def result_path(run: str, test_set: str, cap: str = "80m") -> Path:
    return RESULTS / f"{run}.{test_set}{'' if cap == '80m' else '.' + cap}.json"


def _eval_group(item: tuple[tuple[str, ...], str]) -> str:
    """Score ``runs`` on one test set in a subprocess (one core), the set read once for all of them."""
    runs, test_set = item
    todo = [r for r in runs if not scored(r, test_set)]
    if not todo:
        return f"{', '.join(runs)} [{test_set}]: done earlier"
    cmd = [sys.executable, str(Path(__file__).resolve()), "eval-worker", test_set, *todo]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}
    run = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    if run.returncode:
        raise SystemExit(f"{todo} [{test_set}]: evaluation failed:\n{run.stdout[-3000:]}")
    return run.stdout.strip()


def scored(run: str, test_set: str) -> bool:
    """Whether ``run`` has results on ``test_set`` at every cap that are not older than its final weights:
    a run retrained, or another run's folder copied in, after its results were written is scored again."""
    paths = [result_path(run, test_set, cap) for cap in CAPS]
    if not all(p.is_file() for p in paths):
        return False
    weights = checkpoint_of(run)
    return not weights.is_file() or min(p.stat().st_mtime for p in paths) >= weights.stat().st_mtime


def cmd_eval_worker(args) -> None:
    """Every run of ``args.runs`` on ``args.test_set`` at each cap, from one inference pass per run.

    The samples are decoded once and kept in memory (400 samples of 256x128 are ~0.6 GB), so the
    methods do not each pay for PNG decoding and event voxelisation; the numbers are those of
    ``eventdc eval --checkpoint CKPT --data DIR --split test [--max-depth 80]`` (a test checks one
    against the other)."""
    import torch

    from eventdc.io import write_text
    from eventdc.metrics import write_json
    from eventdc.runtime.data import build_eval_dataset
    from eventdc.runtime.scoring import evaluate_at_caps, load_method

    torch.set_num_threads(1)
    cache: dict[str, CachedDataset] = {}
    lines = []
    for run in args.runs:
        method_name = method_of(run)
        source = method_source(run)
        method = load_method(**source)
        key = json.dumps(method.data_config, sort_keys=True, default=str)
        if key not in cache:
            cache[key] = CachedDataset(build_eval_dataset(str(DATA[args.test_set]), "test", method.data_config))
        per_image = PerImageRMSE()  # for `paired`, from the same pass
        by_cap = evaluate_at_caps(method.model, cache[key], CAPS, event_channels=method.event_channels,
                                  batch_size=4, progress=False, on_image=per_image)
        if weights := _weights_id(source):
            per_image.save(per_image_path(run, args.test_set), weights)
        for cap, results in by_cap.items():
            write_json(result_path(run, args.test_set, cap), results)
            region = "lidar_fov" if cap == "80m" else "all"
            lines.append(f"{run} [{args.test_set}, {cap}]: {region} {results[region]['rmse_mm']:.0f} mm")
        archived = RESULTS / f"{run}.val_history.json"
        # The committed history belongs to the weights that scored the headline set: a run trained again
        # and scored on one new set only (fresh-17's retrains) must not replace the history of the run
        # whose numbers every other set's results are.
        if method_name in TRAINED and (RUNS / run / "val_history.json").is_file() and \
                (args.test_set == HEADLINE[1] or not archived.is_file()):
            write_text(archived, (RUNS / run / "val_history.json").read_text())
    print("\n".join(lines))


class CachedDataset:
    """A dataset whose items are read once; ``layout`` passes through (evaluate reads motion masks' presence)."""

    def __init__(self, dataset):
        self.layout = getattr(dataset, "layout", None)
        self.items = [dataset[i] for i in range(len(dataset))]

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, index: int) -> dict:
        return self.items[index]


def _groups(runs: list[str], jobs: int) -> list[tuple[str, ...]]:
    """``jobs`` groups of about equal cost (longest first onto the lightest group)."""
    groups: list[list[str]] = [[] for _ in range(jobs)]
    cost = lambda r: TRAINED.get(method_of(r), 0.3)
    for r in sorted(runs, key=cost, reverse=True):
        min(groups, key=lambda g: sum(map(cost, g))).append(r)
    return [tuple(g) for g in groups if g]


BASELINES = tuple(m for m in TRAINED if not m.startswith("eventdc"))
# The headline: region, and the test set that ranks the baselines.
HEADLINE = ("lidar_fov", "blur")
# The model's targets (docs/benchmark.md, "Targets"): eventdc-tiny's RMSE (80 m) at least this many per cent
# below the comparison's, in each region; "baseline" is the best learned RGB-D baseline of that region,
# "twin" eventdc-tiny-no-events of the same budget and seed. 0 % on lidar_fov means "not worse".
TARGETS = (("lidar_fov", "baseline", 0.0), ("lidar_fov_dynamic", "baseline", 10.0), ("dynamic", "baseline", 10.0),
           ("lidar_fov_dynamic", "twin", 5.0), ("dynamic", "twin", 5.0))


# Every fresh-seed test set's images as one set, a row of report's comparison and targets tables: the sets'
# RMSEs weighted by their images with the region, which is the mean per-image RMSE over their union.
POOLED = {"fresh-pooled": tuple(t for t in DATA if t.startswith("fresh"))}


def _rmse(run: str, region: str = HEADLINE[0], test_set: str = HEADLINE[1], cap: str = "80m") -> float:
    """``run``'s RMSE in mm in ``region`` on ``test_set`` (a :data:`POOLED` name too); inf where it is not scored."""
    if test_set in POOLED:
        parts = [(_results(run, t, cap) or {}).get(region) for t in POOLED[test_set]]
        if not all(parts):
            return float("inf")
        return sum(p["rmse_mm"] * p["num_images"] for p in parts) / sum(p["num_images"] for p in parts)
    return (_results(run, test_set, cap) or {}).get(region, {}).get("rmse_mm", float("inf"))


def budget_and_seed(suffix: str) -> tuple[str, str]:
    """A run suffix's budget part ("" for the common budget, else e.g. ``.steps8000``) and its seed ("0" where
    it has no ``.seedS``)."""
    budget, _, seed = suffix.partition(".seed")
    return budget, seed or "0"


def baseline_run(method: str, suffix: str, test_set: str) -> str:
    """The run of baseline ``method`` that eventdc-tiny's run of ``suffix`` (budget and seed, e.g.
    ``.steps4000.seed1``) is compared with: the baseline's own run of that seed where it has one scored
    on ``test_set``, else its seed 0 at that budget."""
    if _rmse(method + suffix, test_set=test_set) < float("inf"):
        return method + suffix
    return method + budget_and_seed(suffix)[0]


def best_non_learned() -> str:
    return min(NON_LEARNED, key=_rmse)


def best_baselines(count: int, region: str = HEADLINE[0], suffix: str = "") -> list[str]:
    """The ``count`` learned RGB-D baselines with the lowest RMSE in ``region`` (blur test set, 80 m)."""
    return sorted(BASELINES, key=lambda m: _rmse(m + suffix, region))[:count]


def figure_methods() -> list[str]:
    return ["eventdc-tiny", "eventdc-tiny-no-events", *best_baselines(1, "lidar_fov_dynamic"), best_non_learned()]


def _runs_on_disk() -> list[str]:
    """Every trained run (a folder with a final checkpoint), common-budget runs first."""
    runs = [p.name for p in sorted(RUNS.iterdir()) if (p / "checkpoints" / "last.pt").is_file()] if RUNS.is_dir() else []
    return sorted(runs, key=lambda r: ("." in r, r))


def _scored_runs() -> list[str]:
    """Every trained run with a score on the headline test set, common-budget runs first."""
    suffix = f".{HEADLINE[1]}.json"
    runs = {p.name[:-len(suffix)] for p in RESULTS.glob(f"*{suffix}")} if RESULTS.is_dir() else set()
    return sorted((r for r in runs if method_of(r) in TRAINED), key=lambda r: ("." in r, r))


def cmd_eval(args) -> None:
    RESULTS.mkdir(parents=True, exist_ok=True)
    if args.only:
        runs = [run_name(m, args.steps, args.seed) if m in TRAINED else m for m in args.only]
    else:
        runs = [*_runs_on_disk(), *NON_LEARNED]
    unfinished = [r for r in runs if method_of(r) in TRAINED and not finished(r)]
    for r in unfinished:  # its last.pt is an intermediate checkpoint: scoring it would be wrong
        _log(f"{r}: not scored, training unfinished ({_finished_step(r)} of {run_steps(r)} steps)")
    runs = [r for r in runs if r not in unfinished]
    for test_set in args.sets:
        _pool(args.jobs, _eval_group, [(g, test_set) for g in _groups(runs, args.jobs)])


def _results(run: str, test_set: str, cap: str = "80m") -> dict | None:
    path = result_path(run, test_set, cap)
    return json.loads(path.read_text()) if path.is_file() else None


def shipped_run(method: str) -> str | None:
    """The run whose final weights are ``method``'s shipped ones (``cpu_bench.py ship`` records its
    checkpoint as ``trained.source``), or None where the method is not shipped."""
    from eventdc.pretrained import read_index

    source = read_index().get(method, {}).get("trained", {}).get("source")
    return Path(source).parent.parent.name if source else None


def method_source(name: str) -> dict[str, str]:
    """``load_method``'s arguments for a run (``runs/cpu-bench/RUN``) or a non-learned method. A run that is
    not on this machine loads the shipped weights where they are that run's (:func:`shipped_run`); any
    other missing run is a clear error, not a traceback."""
    if method_of(name) not in TRAINED:
        if name not in NON_LEARNED:
            raise SystemExit(f"{name!r} is neither a trained method's run nor one of {', '.join(NON_LEARNED)}")
        return {"model": name}
    if checkpoint_of(name).is_file():
        return {"checkpoint": str(checkpoint_of(name))}
    if shipped_run(method_of(name)) == name:
        _log(f"{name}: not at {RUNS / name}; using the shipped {method_of(name)}, which is that run's weights")
        return {"checkpoint": method_of(name)}
    raise SystemExit(f"{name}: no final weights at {checkpoint_of(name)}, and the shipped {method_of(name)} (if any) "
                     f"is another run's; train it first (python benchmarks/cpu_bench.py train --only "
                     f"{method_of(name)} ...)")


def _load(run: str):
    from eventdc.runtime.scoring import load_method

    return load_method(**method_source(run)).model


def _latency_ms(run: str, threads: int) -> tuple[int, float]:
    """(parameters, median ms) of the method's model as its config builds it: the weights do not change
    the time, so a method is timed on a machine that does not hold its checkpoint too."""
    import torch

    from eventdc.runtime.batch import synthetic_batch
    from eventdc.config import load_config
    from eventdc.models import build_model
    from eventdc.runtime.device import median_latency_ms

    torch.set_num_threads(threads)
    if method_of(run) in TRAINED:
        spec = load_config(CONFIGS / f"{method_of(run)}.yaml")["model"]
        model = build_model(spec["name"], **(spec.get("overrides") or {})).eval()
    else:
        model = _load(run).eval()
    inputs = synthetic_batch(256, 128)

    def forward():
        with torch.no_grad():
            model(inputs)

    return sum(p.numel() for p in model.parameters()), median_latency_ms(forward, 20, 5)


def _fmt(res: dict | None, region: str, key: str = "rmse_mm", digits: int = 0) -> str:
    return "-" if res is None or region not in res else f"{res[region][key]:.{digits}f}"


def history_path(run: str) -> Path:
    """A run's validation history: the committed copy, else the run folder's."""
    archived = RESULTS / f"{run}.val_history.json"
    return archived if archived.is_file() else RUNS / run / "val_history.json"


def read_history(run: str) -> list[dict]:
    """A run's validations (:func:`history_path`), oldest first; empty where it has none."""
    path = history_path(run)
    return json.loads(path.read_text()) if path.is_file() else []


def convergence(run: str, region: str = "lidar_fov") -> tuple[int, float | None]:
    """(steps, relative change of the validation RMSE over the last quarter of the steps)."""
    key = f"{region}/rmse_mm"
    points = [(h["step"], h[key]) for h in read_history(run) if key in h]
    if len(points) < 2:
        return (points[-1][0] if points else 0), None
    last_step, last = points[-1]
    quarter = [v for step, v in points if step >= 0.75 * last_step]
    start = quarter[0] if len(quarter) > 1 else points[-2][1]
    return last_step, (last - start) / start


# Columns of the main tables: (test set, cap, region, metric), one header each.
MAIN_COLUMNS = [("80m", "lidar_fov", "rmse_mm"), ("80m", "lidar_fov", "mae_mm"),
                ("80m", "lidar_fov_dynamic", "rmse_mm"), ("80m", "lidar_fov_dynamic", "mae_mm"),
                ("80m", "dynamic", "rmse_mm"), ("80m", "static", "rmse_mm"),
                ("full", "all", "rmse_mm"), ("full", "dynamic", "rmse_mm")]


def _header(columns) -> str:
    names = {"rmse_mm": "RMSE", "mae_mm": "MAE"}
    return " | ".join(f"{region} {names[key]} ({'80 m' if cap == '80m' else 'full'})" for cap, region, key in columns)


def _row(run: str, test_set: str, columns=MAIN_COLUMNS) -> str:
    return " | ".join(_fmt(_results(run, test_set, cap), region, key) for cap, region, key in columns)


def _paired(run_a: str, run_b: str, region: str, test_set: str) -> str:
    a, b = _rmse(run_a, region, test_set), _rmse(run_b, region, test_set)
    if not (a < float("inf") and b < float("inf")):
        return "-"
    return f"{b - a:+.0f} ({(b - a) / b * 100:+.1f} %)"


def best_baseline_run(suffix: str, region: str, test_set: str) -> str | None:
    """The run of the learned RGB-D baseline with the lowest RMSE in ``region`` on ``test_set`` that eventdc-tiny's
    run of ``suffix`` is compared with (:func:`baseline_run`), or None where no baseline is scored there."""
    runs = [baseline_run(m, suffix, test_set) for m in BASELINES]
    best = min(runs, key=lambda r: _rmse(r, region, test_set))
    return best if _rmse(best, region, test_set) < float("inf") else None


def target_margin(suffix: str, region: str, against: str, test_set: str) -> float | None:
    """How far eventdc-tiny's run of ``suffix`` is below its comparison (:data:`TARGETS`) in ``region`` on
    ``test_set``, in % of the comparison's RMSE; None where either has no score there."""
    other = best_baseline_run(suffix, region, test_set) if against == "baseline" else "eventdc-tiny-no-events" + suffix
    if other is None:
        return None
    a, b = _rmse("eventdc-tiny" + suffix, region, test_set), _rmse(other, region, test_set)
    if not (a < float("inf") and b < float("inf")):
        return None
    return (b - a) / b * 100


def _target_cell(suffix: str, region: str, against: str, percent: float, test_set: str) -> str:
    """:func:`target_margin` to two decimals, and whether that meets ``percent``."""
    below = target_margin(suffix, region, against, test_set)
    return "-" if below is None else f"{below:+.2f} % {'met' if below >= percent else 'missed'}"


def _seeds_cell(suffixes: list[str], region: str, against: str, percent: float, test_set: str) -> str:
    """The mean of :func:`target_margin` over the seeds that have it, its standard deviation over them (n - 1), its
    lowest, and in how many seeds it meets ``percent``. Against the baseline only the seeds with the baseline's own
    run of that seed count: a seed-0 stand-in would count seed 0's baseline twice."""
    if against == "baseline":
        runs = {s: best_baseline_run(s, region, test_set) for s in suffixes}
        suffixes = [s for s, run in runs.items() if run is not None and run == method_of(run) + s]
    margins = [m for m in (target_margin(s, region, against, test_set) for s in suffixes) if m is not None]
    if len(margins) < 2:
        return "-"
    mean, sd = statistics.mean(margins), statistics.stdev(margins)
    met = sum(m >= percent for m in margins)
    return (f"{mean:+.2f} % {'met' if mean >= percent else 'missed'} "
            f"(sd {sd:.2f}; lowest {min(margins):+.2f} %; {met} of {len(margins)} seeds)")


def cmd_report(args) -> None:
    from eventdc.runtime.device import cpu_name

    methods = [*EVENTDC, *[m for m in TRAINED if m not in ABLATIONS and m not in EVENTDC], *NON_LEARNED]
    test_sets = [t for t in TEST_SETS if t in args.sets]  # in the tables' order, whatever the command's
    options = (" --latency" if args.latency else "") + \
        ("" if test_sets == list(TEST_SETS) else " --sets " + " ".join(test_sets))
    lines = [f"cpu-bench v2 results: `python benchmarks/cpu_bench.py report{options}`, "
             f"{cpu_name()}, no GPU, {datetime.date.today().isoformat()}. "
             "RMSE/MAE in mm; `80 m`: GT to 80 m (the headline), `full`: the whole frame to 200 m.", ""]
    lat = {}
    if args.latency and "blur" in test_sets:  # the latency column is the blur table's
        for m in [m for m in [*methods, *ABLATIONS[1:]] if _results(m, "blur")]:  # trained and scored
            lat[m] = _latency_ms(m, args.threads)
            _log(f"latency {m}: {lat[m][1]:.1f} ms")
    for test_set in test_sets:
        title = TITLES[test_set]
        extra = "params (M) | latency (ms) | " if test_set == "blur" and lat else ""
        lines += [f"### Common budget, test set with {title}", "",
                  f"| method | {extra}{_header(MAIN_COLUMNS)} |", "|" + "---|" * (1 + len(MAIN_COLUMNS) + 2 * bool(extra))]
        for m in [m for m in [*methods, *ABLATIONS[1:]] if _results(m, test_set)]:
            cells = (f"{lat[m][0] / 1e6:.2f} | {lat[m][1]:.1f} | " if m in lat else "- | - | ") if extra else ""
            lines.append(f"| {m} | {cells}{_row(m, test_set)} |")
        lines.append("")
    runs = [r for r in _scored_runs() if any(_results(r, t) for t in test_sets)]  # rows with a number
    if runs:
        columns = [("80m", "lidar_fov", "rmse_mm"), ("80m", "lidar_fov_dynamic", "rmse_mm"), ("80m", "dynamic", "rmse_mm")]
        lines += ["### Every trained run, common budget first (convergence: change of the validation lidar_fov "
                  "RMSE over the last quarter of the steps)", "",
                  "| run | steps | convergence | " + " | ".join(f"{t}: {_header([c])}" for t in test_sets
                                                                for c in columns) + " |",
                  "|" + "---|" * (3 + len(test_sets) * len(columns))]
        for r in runs:
            steps, change = convergence(r)
            conv = "-" if change is None else f"{change * 100:+.1f} %"
            lines.append(f"| {r} | {steps} | {conv} | " + " | ".join(_row(r, t, [c]) for t in test_sets
                                                                   for c in columns) + " |")
        lines.append("")
    pairs = sorted({r[len("eventdc-tiny"):] for r in runs if method_of(r) == "eventdc-tiny"})
    if pairs:
        lines += ["### What the events do: eventdc-tiny-no-events minus eventdc-tiny, same budget and seed "
                  "(RMSE, mm; positive = the events help)", "",
                  "| budget | " + " | ".join(f"{t}: {reg}" for t in test_sets for reg in ("lidar_fov_dynamic", "dynamic"))
                  + " |", "|" + "---|" * (1 + 2 * len(test_sets))]
        for suffix in pairs:
            tiny, twin = "eventdc-tiny" + suffix, "eventdc-tiny-no-events" + suffix
            lines.append(f"| {suffix or 'common'} | " + " | ".join(_paired(tiny, twin, reg, t) for t in test_sets
                                                                for reg in ("lidar_fov_dynamic", "dynamic")) + " |")
        lines += ["", "### eventdc-tiny against the best RGB-D baseline of each region at the same budget "
                  "(RMSE, mm; positive = eventdc-tiny is better; each baseline's run of the same seed where it has "
                  "one, else its seed 0, and at a longer budget only those trained at it; fresh-pooled: every fresh-seed "
                  "set's images as one set)", "",
                  "| budget | test set | " + " | ".join(("lidar_fov", "lidar_fov_dynamic", "dynamic")) + " |", "|---|---|---|---|---|"]
        target_sets = test_sets + [name for name, members in POOLED.items() if set(members) <= set(test_sets)]
        scored_sets = {suffix: [t for t in target_sets if _rmse("eventdc-tiny" + suffix, test_set=t) < float("inf")]
                       for suffix in pairs}  # rows with a number
        for suffix in pairs:
            budget = budget_and_seed(suffix)[0]
            for t in scored_sets[suffix]:
                cells = []
                for reg in ("lidar_fov", "lidar_fov_dynamic", "dynamic"):
                    best = best_baseline_run(suffix, reg, t)
                    label = best if best is None or method_of(best) + budget != best else method_of(best)
                    cells.append("-" if best is None else f"{label}: " + _paired("eventdc-tiny" + suffix, best, reg, t))
                lines.append(f"| {suffix or 'common'} | {t} | " + " | ".join(cells) + " |")
        lines += ["", "### The model's targets (docs/benchmark.md, judged at 8000 steps): how far eventdc-tiny's RMSE "
                  "(80 m) is below the comparison's, in % of the comparison's, per budget, seed and test set (fresh-pooled: "
                  "the images of every fresh-seed set as one set, where all are chosen and scored)", "",
                  "| budget | test set | " + " | ".join(f"{reg} vs {against} (>= {percent:g} %)"
                                                       for reg, against, percent in TARGETS) + " |",
                  "|" + "---|" * (2 + len(TARGETS))]
        for suffix in pairs:
            for t in scored_sets[suffix]:
                lines.append(f"| {suffix or 'common'} | {t} | "
                             + " | ".join(_target_cell(suffix, *target, t) for target in TARGETS) + " |")
        budgets = sorted({budget_and_seed(s)[0] for s in pairs}, key=lambda b: int(b[len(".steps"):] or 0))
        rows = [(b, t, [s for s in pairs if budget_and_seed(s)[0] == b  # the seeds with the pair scored on t
                        and target_margin(s, "dynamic", "twin", t) is not None])
                for b in budgets for t in target_sets]
        rows = [(b, t, seeds) for b, t, seeds in rows if len(seeds) > 1]
        if rows:
            lines += ["", "### The model's targets over the seeds: the mean of each seed's margin (the table above), "
                      "its standard deviation over the seeds, its lowest, and in how many seeds it is met, per budget "
                      "and test set; against the baseline, only the seeds with the baseline's run of that seed", "",
                      "| budget | test set | seeds | " + " | ".join(f"{reg} vs {against} (>= {percent:g} %)"
                                                                 for reg, against, percent in TARGETS) + " |",
                      "|" + "---|" * (3 + len(TARGETS))]
            for b, t, seeds in rows:
                names = ", ".join(budget_and_seed(s)[1] for s in seeds)
                lines.append(f"| {b or 'common'} | {t} | {names} | "
                             + " | ".join(_seeds_cell(seeds, *target, t) for target in TARGETS) + " |")
        lines.append("")
    text = "\n".join(lines) + "\n"
    from eventdc.io import write_text

    write_text(RUNS / "report.md", text)
    print(text)


def cmd_figure(args) -> None:
    import numpy as np
    import torch

    from eventdc.runtime.batch import predict
    from eventdc.runtime.data import build_eval_dataset
    from eventdc.viz import colorize_depth, colorize_sparse, compose_panel, error_map, event_frame_image, write_panel

    # Each point's capture instant for eventdc-tiny's deskew; the other methods do not read it.
    dataset = build_eval_dataset(str(DATA["blur"]), "test", {"options": {"point_times": True}})
    # The test frames with the largest moving area, one per sequence.
    raws = [dataset.raw(i) for i in range(len(dataset))]
    moving = sorted(((float((r["motion"] > 0).mean()) if r.get("motion") is not None else 0.0, i)
                     for i, r in enumerate(raws)), reverse=True)
    picks, seen = [], set()
    for _, i in moving:
        if dataset.samples[i].sequence not in seen:
            picks.append(i)
            seen.add(dataset.samples[i].sequence)
        if len(picks) == args.rows:
            break
    methods = args.methods or figure_methods()
    models = {m: _load(m).eval() for m in methods}
    columns = max(4, len(models))
    tiles = []

    def add_row(row):
        blank = np.zeros_like(row[0][1])
        tiles.extend(row + [("", blank)] * (columns - len(row)))

    for i in picks:
        sample = dataset[i]
        batch = {k: (v[None] if torch.is_tensor(v) else v) for k, v in sample.items()}
        gt = sample["gt"][0].numpy()
        add_row([("RGB", (sample["rgb"].permute(1, 2, 0).numpy() * 255).astype(np.uint8)[..., ::-1]),
                 ("events", event_frame_image(raws[i]["events"], *gt.shape)),
                 ("sparse LiDAR", colorize_sparse(sample["sparse"][0].numpy())), ("GT", colorize_depth(gt))])
        preds = {m: predict(model, batch)[0, 0].numpy() for m, model in models.items()}
        add_row([(m, colorize_depth(p)) for m, p in preds.items()])
        add_row([(f"{m} error", error_map(p, gt)) for m, p in preds.items()])
    out = Path(args.out)
    write_panel(out, compose_panel(tiles, columns=columns))
    _log(f"wrote {out}")


def shipped_methods() -> list[str]:
    """What goes in the package: eventdc-tiny, its no-events twin (so that users see what the events do)
    and the two best learned baselines on the headline region (20 MB in all)."""
    return ["eventdc-tiny", "eventdc-tiny-no-events", *best_baselines(2)]


def cmd_ship(args) -> None:
    from eventdc.pretrained import read_index, remove_pretrained

    shipped = shipped_methods()
    for name in [n for n in read_index() if n not in shipped]:  # the set stays within 20 MB
        remove_pretrained(name)
        _log(f"removed {name} from the shipped weights")
    for method in args.only or shipped:
        if method not in shipped:
            raise SystemExit(f"{method} is not among the shipped methods ({', '.join(shipped)})")
        run = run_name(method, args.steps, args.seed)
        steps = args.steps or protocol_steps(method)
        cmd = EVENTDC_CLI + ["pretrained", "add", method, "--from", str(checkpoint_of(run)), "--replace",
                             "--command", f"python benchmarks/cpu_bench.py train --only {method} --steps {steps} "
                             f"--seed {args.seed}  (= eventdc train --config configs/cpu-bench/{method}.yaml "
                             f"train.steps={steps} seed={args.seed})",
                             "--metrics", str(result_path(run, "blur")),
                             "--metrics-command", f"python benchmarks/cpu_bench.py eval --only {method} --steps {steps} "
                             f"--seed {args.seed}",
                             "--notes", f"cpu-bench v2 (docs/benchmark.md): fullsyn-cpu engine v3 seed 0, {steps} steps "
                             "of batch 4, 128x128 crops, final weights; metrics on its 400 test samples with blur, "
                             "GT to 80 m"]
        subprocess.run(cmd, cwd=ROOT, check=True)


def paired_bootstrap(a: dict[str, list[float]], b: dict[str, list[float]], draws: int = 2000,
                     seed: int = 0) -> tuple[float, float, float]:
    """``mean(a) / mean(b) - 1`` of two methods' per-image values over the same images, grouped by
    sequence (``{sequence: [value per image]}``, NaN where an image lacks the region), and its 95 %
    interval from a bootstrap that resamples whole sequences (a sequence's frames are not independent)."""
    import numpy as np

    sequences = sorted(a)
    if sorted(b) != sequences or any(len(a[s]) != len(b[s]) for s in sequences):
        raise ValueError("paired_bootstrap needs both methods' values on the same images")
    values_a = [np.asarray(a[s], float) for s in sequences]
    values_b = [np.asarray(b[s], float) for s in sequences]

    def change(picks) -> float:
        return float(np.nanmean(np.concatenate([values_a[i] for i in picks]))
                     / np.nanmean(np.concatenate([values_b[i] for i in picks])) - 1)

    rng = np.random.default_rng(seed)
    draws_ = [change(rng.integers(0, len(sequences), len(sequences))) for _ in range(draws)]
    low, high = np.nanpercentile(draws_, [2.5, 97.5])
    return change(range(len(sequences))), float(low), float(high)


def per_image_path(run: str, test_set: str) -> Path:
    """Where a run's per-image RMSE on a test set is kept (beside the runs: it belongs to their weights)."""
    return RUNS / ".per-image" / f"{run}.{test_set}.json"


def _weights_id(source: dict[str, str]) -> str | None:
    """The sha256 of the weights a source loads (None for a non-learned method: nothing to key on)."""
    from eventdc.pretrained import resolve_checkpoint, sha256_file

    return sha256_file(resolve_checkpoint(source["checkpoint"])) if "checkpoint" in source else None


class PerImageRMSE:
    """Collects ``{region: {sequence: [RMSE in mm per image]}}`` over ``eventdc.metrics.REGIONS`` at the
    80 m cap (NaN where an image lacks the region) from :class:`eventdc.runtime.scoring.ScoredImage` s: the
    values whose mean is the region's ``rmse_mm`` in ``eventdc eval --max-depth 80``."""

    def __init__(self) -> None:
        from eventdc.metrics import REGIONS

        self.values: dict[str, dict[str, list[float]]] = {r: {} for r in REGIONS}

    def __call__(self, image) -> None:
        from eventdc.metrics import MetricAccumulator

        metrics = MetricAccumulator(max_depth=CAPS["80m"]).add(image.depth, image.gt, image.motion, image.sparse)
        for region, by_sequence in self.values.items():
            rmse = metrics[region]["rmse_mm"] if metrics.get(region) else float("nan")
            by_sequence.setdefault(image.sequence, []).append(rmse)

    def save(self, path: Path, weights: str) -> None:
        from eventdc.io import write_text

        write_text(path, json.dumps({"weights": weights, "regions": self.values}))


def _per_image_rmse(name: str, test_set: str, regions: tuple[str, ...]) -> dict[str, dict[str, list[float]]]:
    """``{region: {sequence: [RMSE in mm per image]}}`` of a run, a shipped model or a non-learned method
    (:func:`method_source`) on ``test_set``'s test split, GT to 80 m. A trained model's values are kept
    (:func:`per_image_path`; ``eval`` writes them as it scores) and reused while its weights are the same. A
    :data:`POOLED` name gives its sets' sequences side by side, each named ``SET/SEQUENCE``."""
    if test_set in POOLED:
        parts = {t: _per_image_rmse(name, t, regions) for t in POOLED[test_set]}
        return {r: {f"{t}/{seq}": v for t, part in parts.items() for seq, v in part[r].items()} for r in regions}
    from eventdc.runtime.data import build_eval_dataset
    from eventdc.runtime.scoring import load_method, scored_images

    source = method_source(name)
    weights, path = _weights_id(source), per_image_path(name, test_set)
    if weights and path.is_file():
        kept = json.loads(path.read_text())
        if kept.get("weights") == weights:
            return {r: kept["regions"][r] for r in regions}
    method = load_method(**source)
    dataset = build_eval_dataset(str(DATA[test_set]), "test", method.data_config)
    collect = PerImageRMSE()
    for image in scored_images(method.model, dataset, batch_size=4, event_channels=method.event_channels):
        collect(image)
    if weights:
        collect.save(path, weights)
    return {r: collect.values[r] for r in regions}


def cmd_paired(args) -> None:
    """How sure a comparison of two methods is: the change of ``--a``'s mean RMSE against ``--b``'s on each
    test set and region, with a 95 % interval from resampling the test set's sequences."""
    import numpy as np
    import torch

    from eventdc.runtime.device import cpu_name

    torch.set_num_threads(args.threads)
    print(f"`python benchmarks/cpu_bench.py paired --a {args.a} --b {args.b} --sets {' '.join(args.sets)}`, "
          f"{cpu_name()}, {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC; RMSE in mm, GT to 80 m, "
          f"{args.draws} bootstrap draws of whole sequences\n")
    print(f"| test set | region | {args.a} | {args.b} | change | 95 % interval |\n|---|---|---|---|---|---|")
    for test_set in args.sets:
        a, b = (_per_image_rmse(name, test_set, PAIRED_REGIONS) for name in (args.a, args.b))
        for r in PAIRED_REGIONS:
            change, low, high = paired_bootstrap(a[r], b[r], args.draws)
            mean = [np.nanmean([v for values in x[r].values() for v in values]) for x in (a, b)]
            print(f"| {test_set} | {r} | {mean[0]:.0f} | {mean[1]:.0f} | {change * 100:+.1f} % | "
                  f"{low * 100:+.1f} to {high * 100:+.1f} % |", flush=True)


PAIRED_REGIONS = ("lidar_fov", "lidar_fov_dynamic", "dynamic")


def val_margins(suffix: str,
                regions: tuple[str, ...] = ("lidar_fov_dynamic", "dynamic")) -> list[tuple[int, list[float]]]:
    """(step, [how far eventdc-tiny's validation RMSE is below its twin's, in % of the twin's, per region])
    at every validation of the last quarter of the steps that both runs of ``suffix`` (budget and seed) have."""
    tiny, twin = ({h["step"]: h for h in read_history(run)} for run in ("eventdc-tiny" + suffix,
                                                                        "eventdc-tiny-no-events" + suffix))
    steps = sorted(set(tiny) & set(twin))
    if not steps:
        return []
    return [(step, [(twin[step][f"{r}/rmse_mm"] - tiny[step][f"{r}/rmse_mm"]) / twin[step][f"{r}/rmse_mm"] * 100
                    for r in regions]) for step in steps if step >= 0.75 * steps[-1]]


def cmd_val_margins(args) -> None:
    """The twin's margin on the validation split at each validation of the last quarter, every pair: how much
    the final weights' moving-object margin moves from one validation to the next."""
    from eventdc.runtime.device import cpu_name

    regions = ("lidar_fov_dynamic", "dynamic")
    suffixes = sorted(path.name[len("eventdc-tiny"):-len(".val_history.json")]
                      for path in RESULTS.glob("eventdc-tiny.*val_history.json"))  # "" (common) among them
    rows = [(s, val_margins(s, regions)) for s in suffixes]
    rows = [(s, m) for s, m in rows if len(m) > 1]
    if not rows:
        raise SystemExit(f"no eventdc-tiny pair with validation histories under {RESULTS}")
    print(f"`python benchmarks/cpu_bench.py val-margins`, {cpu_name()}, "
          f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC; eventdc-tiny's validation RMSE below "
          "its twin's, in % of the twin's, at each validation of the last quarter (val split, GT to 80 m)\n")
    print("| budget | region | margin at each validation (step: %) | lowest | highest | final |\n"
          "|---|---|---|---|---|---|")
    for suffix, margins in rows:
        for i, region in enumerate(regions):
            values = [m[i] for _, m in margins]
            cells = ", ".join(f"{step}: {m[i]:+.1f}" for step, m in margins)
            print(f"| {suffix or 'common'} | {region} | {cells} | {min(values):+.1f} | {max(values):+.1f} | "
                  f"{values[-1]:+.1f} |")


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("data")
    d.add_argument("--workers", type=int, default=2)
    for name in ("train", "eval", "ship"):
        s = sub.add_parser(name)
        if name != "ship":
            s.add_argument("--jobs", type=int, default=2, help="runs side by side (one core each)")
        s.add_argument("--only", nargs="+", help="these methods only")
        s.add_argument("--steps", type=_positive, help="training steps (default: the protocol's, the common budget)")
        s.add_argument("--seed", type=_non_negative, default=0, help="training seed (default 0)")
    sub.choices["eval"].add_argument("--sets", nargs="+", choices=list(DATA), default=list(DATA),
                                     help="test sets to score (default all)")
    sub.choices["ship"].help = ("make the shipped weights eventdc-tiny, its no-events twin and the 2 best baselines "
                                "(other entries are removed)")
    w = sub.add_parser("eval-worker", help="(internal) score runs on one test set in this process")
    w.add_argument("test_set", choices=list(DATA))
    w.add_argument("runs", nargs="+")
    r = sub.add_parser("report")
    r.add_argument("--latency", action="store_true", help="also time every method (run on a quiet machine)")
    r.add_argument("--threads", type=int, default=2)
    r.add_argument("--sets", nargs="+", choices=list(DATA), default=list(DATA),
                   help="test sets in the tables (default all)")
    f = sub.add_parser("figure")
    f.add_argument("--methods", nargs="+", help="default: eventdc-tiny, its no-events ablation, the best "
                   "learned baseline and the best non-learned method on the blur test set")
    f.add_argument("--rows", type=int, default=3)
    f.add_argument("--out", default=str(ROOT / "docs" / "img" / "cpu_bench_dynamic.png"))
    q = sub.add_parser("paired", help="two methods' RMSE change on each test set, with a 95 %% interval over "
                       "its sequences (a paired bootstrap)")
    q.add_argument("--a", required=True, help="a run (runs/cpu-bench/RUN, or the shipped weights where they are "
                   "that run's) or a non-learned method")
    q.add_argument("--b", required=True, help="the same, to compare against")
    q.add_argument("--sets", nargs="+", choices=[*DATA, *POOLED], default=["blur", "fresh-13"])
    q.add_argument("--draws", type=_positive, default=2000)
    q.add_argument("--threads", type=int, default=2)
    sub.add_parser("val-margins", help="the twin's margin on the validation split at each validation of the last "
                   "quarter, every eventdc-tiny pair (from the committed validation histories)")
    args = p.parse_args(argv)
    commands = {"data": cmd_data, "train": cmd_train, "eval": cmd_eval, "eval-worker": cmd_eval_worker,
                "report": cmd_report, "figure": cmd_figure, "ship": cmd_ship, "paired": cmd_paired,
                "val-margins": cmd_val_margins}
    commands[args.command](args)


if __name__ == "__main__":
    main()
