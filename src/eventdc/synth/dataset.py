"""Writing engine datasets: workers, shards, resume and merge.

Protocol on disk (on top of docs/dataset-format.md):

* ``ROOT/synth.yaml`` is written first and holds the generator parameters. A run into a folder
  whose ``synth.yaml`` differs, or that holds anything else, is refused.
* A sample's events go to ``SEQUENCE/.events/NNNNNN.npy`` before its line in ``timestamps.txt``.
  When every sample of a sequence is there, ``events.h5`` is written from those parts (in time
  order) and the parts are removed. A sequence is complete when ``events.h5`` exists.
* When all sequences are complete, the splits and ``meta.yaml`` are written (the dataset is then
  finished). Shards (``--shard i/n`` takes sequences ``i, i+n, ...``) may share one folder, or
  write their own folders that ``merge_datasets`` joins.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import shutil
import sys
from pathlib import Path
from typing import Any, Iterator

import numpy as np
from tqdm import tqdm

from eventdc.datasets.layout import DatasetWriter, SequenceWriter, read_timestamps, frame_name, make_meta
from eventdc.errors import EventDCError
from eventdc.events.stream import EventStream
from eventdc.io import atomic_path, read_yaml, remove_stale_temps, write_yaml
from eventdc.synth.config import ENGINE_VERSION, SynthConfig, event_window_offsets, make_config, zoom_blur_range
from eventdc.synth.engine import SequenceEngine
from eventdc.synth.lidars import LIDAR_MODELS

PARAMS_FILE = "synth.yaml"
PARTS = ".events"


def sequence_name(index: int) -> str:
    return f"seq_{index:05d}"


def parse_shard(text: str | None) -> tuple[int, int]:
    """``"i/n"`` -> (i, n) with 0 <= i < n."""
    if text is None:
        return 0, 1
    i, sep, n = str(text).partition("/")
    if not sep or not i.strip().isdigit() or not n.strip().isdigit() or int(n) < 1 or int(i) >= int(n):
        raise EventDCError(f"--shard must be i/n with 0 <= i < n (e.g. 0/4), got {text!r}")
    return int(i), int(n)


def generator_params(preset: str, cfg: SynthConfig, seed: int, sequences: int, frames: int, first_sequence: int = 0,
                     val_sequences: int | None = None, test_sequences: int | None = None) -> dict[str, Any]:
    params = {"name": "eventdc.synth", "engine_version": ENGINE_VERSION, "preset": preset, "seed": int(seed),
              "sequences": int(sequences), "frames_per_seq": int(frames), "config": cfg.to_dict()}
    # Written only when set, so that folders made before these options existed still resume.
    if first_sequence:
        params["first_sequence"] = int(first_sequence)
    if val_sequences is not None or test_sequences is not None:
        params["val_sequences"], params["test_sequences"] = _eval_counts(sequences, val_sequences, test_sequences)
    return params


def _default_counts(sequences: int) -> tuple[int, int]:
    """Default (val, test) sequence counts: ~10 % each, at least one; with 2 sequences one test and no
    val, with 1 none (train only): a split never repeats another's samples."""
    if sequences >= 3:
        default = max(1, int(math.ceil(0.1 * sequences)))
        return default, default
    return 0, sequences - 1


def _eval_counts(sequences: int, val: int | None, test: int | None) -> tuple[int, int]:
    default_val, default_test = _default_counts(sequences)
    val, test = default_val if val is None else int(val), default_test if test is None else int(test)
    if val < 0 or test < 0 or val + test > sequences:
        raise EventDCError(f"--val-sequences {val} and --test-sequences {test} must be >= 0 and leave at most "
                           f"--sequences {sequences} in all")
    return val, test


def split_counts(sequences: int, val: int | None = None, test: int | None = None) -> dict[str, int]:
    """Sequences per split for ``--sequences``, ``--val-sequences`` and ``--test-sequences``."""
    n_val, n_test = _eval_counts(sequences, val, test)
    return {"train": sequences - n_val - n_test, "val": n_val, "test": n_test}


def empty_split_warning(sequences: int, val: int | None, test: int | None) -> str | None:
    """A one-line note naming the splits that the default counts leave empty (None if there are none,
    or if the counts that empty them were asked for)."""
    n_val, n_test = _eval_counts(sequences, val, test)
    empty = [name for name, n, asked in (("val", n_val, val), ("test", n_test, test)) if n == 0 and asked is None]
    if not empty:
        return None
    return (f"{sequences} sequence{'s' if sequences > 1 else ''}: the {' and '.join(empty)} split"
            f"{'s are' if len(empty) > 1 else ' is'} empty (train {sequences - n_val - n_test}, val {n_val}, "
            f"test {n_test} sequences; splits hold whole sequences). Use --sequences 3 or more, or set "
            "--val-sequences / --test-sequences")


def sequence_indices(params: dict) -> list[int]:
    """The engine's sequence numbers in a folder: ``first_sequence`` onwards."""
    first = int(params.get("first_sequence", 0))
    return list(range(first, first + int(params["sequences"])))


def _params_diff(a: dict, b: dict, prefix: str = "") -> list[str]:
    keys = sorted(set(a) | set(b))
    out = []
    for k in keys:
        va, vb = a.get(k), b.get(k)
        if isinstance(va, dict) and isinstance(vb, dict):
            out += _params_diff(va, vb, f"{prefix}{k}.")
        elif va != vb:
            out.append(f"{prefix}{k}: {vb!r} there, {va!r} asked")
    return out


def claim_folder(root: Path, params: dict) -> None:
    """Create ``root`` for this dataset, or check that it already holds the same one."""
    params_path = root / PARAMS_FILE
    if params_path.is_file():
        there = read_yaml(params_path) or {}
        if there.get("engine_version") != params["engine_version"]:
            raise EventDCError(f"was written by engine version {there.get('engine_version')} (this is "
                               f"{params['engine_version']}, which makes other bytes); choose another --out", root)
        diff = _params_diff(params, there)
        if diff:
            raise EventDCError("holds a different dataset (" + "; ".join(diff[:4]) + (" ..." if len(diff) > 4 else "")
                               + "); choose another --out", root)
        return
    if root.exists():
        if not root.is_dir():
            raise EventDCError("exists and is not a folder", root)
        if any(root.iterdir()):
            raise EventDCError(f"is not empty and has no {PARAMS_FILE}: it holds something else; choose another --out", root)
    root.mkdir(parents=True, exist_ok=True)
    write_yaml(params_path, params)


def _sequence_writer(root: Path, engine: SequenceEngine, name: str) -> SequenceWriter:
    return SequenceWriter(root, name, engine.K, engine.extrinsics, engine.lidar_sweep)


def sequence_complete(root: Path, name: str) -> bool:
    return (root / name / "events.h5").is_file()


def _save_part(path: Path, events: EventStream) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.save(f, np.stack([events.x.astype(np.int64), events.y.astype(np.int64), events.t.astype(np.int64),
                                 events.p.astype(np.int64)]))


def _load_part(path: Path, width: int, height: int) -> EventStream:
    try:
        a = np.load(path)
    except (OSError, ValueError) as exc:
        raise EventDCError(f"unreadable event part ({exc}); delete it and its timestamps.txt line to redo", path) from None
    return EventStream.from_arrays(a[0], a[1], a[2], a[3], width, height)


def _finish_sequence(writer: SequenceWriter, frames: int, width: int, height: int) -> None:
    parts = writer.dir / PARTS
    chunks = [_load_part(parts / f"{frame_name(i)}.npy", width, height) for i in range(frames)]
    writer.write_events(chunks, width, height)
    shutil.rmtree(parts, ignore_errors=True)


def _splits(names: list[str], frames: int, val: int | None = None, test: int | None = None) -> dict[str, list[str]]:
    """Whole sequences per split: the last ``test`` sequences test, the ``val`` before them val (by default
    ~10 % each, see ``_default_counts``); no sample is in two splits."""
    keys = [[f"{n}/{frame_name(i)}" for i in range(frames)] for n in names]
    val, test = _eval_counts(len(names), val, test)
    cut_val, cut_test = len(names) - val - test, len(names) - test
    return {"train": [k for ks in keys[:cut_val] for k in ks], "val": [k for ks in keys[cut_val:cut_test] for k in ks],
            "test": [k for ks in keys[cut_test:] for k in ks]}


def blur_description(cfg: SynthConfig) -> str:
    """The camera's blur in words (meta.yaml, ``eventdc synth-presets``)."""
    lo, hi = zoom_blur_range(cfg)
    motion = "true motion blur" if cfg.motion_blur else "no motion blur"
    if hi <= 0:
        return motion + ", no zoom blur"
    speed = f" x min(1, ego speed / {cfg.radial_blur_ref_speed_mps:g} m/s)" if cfg.radial_blur_ref_speed_mps > 0 else ""
    return f"{motion} + zoom blur {lo:g}-{hi:g}{speed}"


def _meta(params: dict) -> dict:
    cfg = params["config"]
    full = make_config(params["preset"], cfg)
    # event_window_us: the window's offsets from the image instant, as every reader slices it.
    return make_meta("eventdc-synth-" + params["preset"], cfg["width"], cfg["height"], event_window_offsets(full),
                     sensors={"camera": f"pinhole, hfov {cfg['hfov_deg']} deg, global shutter, " + blur_description(full),
                              "events": f"ESIM simulator, preset {cfg['event_preset']}, {full.event_window} window",
                              "lidar": f"{cfg['lidar_model']} ({len(LIDAR_MODELS[cfg['lidar_model']])} beams"
                                       f"{', keep ' + str(cfg['lidar_beams_keep']) if cfg['lidar_beams_keep'] else ''}), "
                                       f"{cfg['lidar_rate_hz']} Hz sweep, latency {cfg['lidar_latency_us']} us"},
                     generator=params)


def finish_if_complete(root: Path, params: dict) -> bool:
    """Write the splits and ``meta.yaml`` once every sequence is complete."""
    names = [sequence_name(i) for i in sequence_indices(params)]
    if not all(sequence_complete(root, n) for n in names):
        return False
    if not (root / "meta.yaml").is_file():
        writer = DatasetWriter(root, _meta(params))
        writer.write_splits(_splits(names, params["frames_per_seq"], params.get("val_sequences"),
                                    params.get("test_sequences")))
        writer.finish()
    return True


# -- workers ----------------------------------------------------------------------------------------
_ENGINES: dict[int, SequenceEngine] = {}
_JOB: dict[str, Any] = {}


def _init_worker(cfg: SynthConfig, seed: int, frames: int, threads: int) -> None:
    import numba

    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    _JOB.update(cfg=cfg, seed=seed, frames=frames)
    _ENGINES.clear()


def _engine(seq: int) -> SequenceEngine:
    if seq not in _ENGINES:
        _ENGINES.clear()  # tasks come sequence by sequence; keep one
        _ENGINES[seq] = SequenceEngine(_JOB["cfg"], _JOB["seed"], seq, _JOB["frames"])
    return _ENGINES[seq]


def _render_task(task: tuple[int, int]):
    seq, frame = task
    return seq, frame, _engine(seq).sample(frame)


def generate_dataset(out: str | os.PathLike, preset: str = "fullsyn-cpu", overrides: list[str] | None = None,
                     sequences: int = 1, frames_per_seq: int = 10, seed: int = 0, workers: int = 1,
                     shard: str | None = None, progress: bool = True, first_sequence: int = 0,
                     val_sequences: int | None = None, test_sequences: int | None = None) -> dict[str, int]:
    """Generate (or resume) a dataset; returns counts of written, skipped and pending samples.

    Sequence ``k`` of a seed is the same scene in every folder, so ``first_sequence`` can re-render
    another folder's test sequences with other sensor settings (the CPU benchmark's no-blur set)."""
    if sequences < 1 or frames_per_seq < 1:
        raise EventDCError(f"--sequences and --frames-per-seq must be >= 1, got {sequences} and {frames_per_seq}")
    if first_sequence < 0:
        raise EventDCError(f"--first-sequence must be >= 0, got {first_sequence}")
    if workers < 1:
        raise EventDCError(f"--workers must be >= 1, got {workers}")
    shard_i, shard_n = parse_shard(shard)
    cfg = make_config(preset, overrides)
    params = generator_params(preset, cfg, seed, sequences, frames_per_seq, first_sequence, val_sequences, test_sequences)
    root = Path(out)
    claim_folder(root, params)
    remove_stale_temps(root)  # left by a killed earlier run (only those an hour old: shards may be writing)
    note = empty_split_warning(sequences, val_sequences, test_sequences)
    if note:
        tqdm.write(f"warning: {root}: {note}", file=sys.stderr)
    mine = [s for s in sequence_indices(params) if s % shard_n == shard_i]
    tasks, skipped = [], 0
    for s in mine:
        name = sequence_name(s)
        if sequence_complete(root, name):
            skipped += frames_per_seq
            shutil.rmtree(root / name / PARTS, ignore_errors=True)  # left by a kill after events.h5
            continue
        stamps = root / name / "timestamps.txt"
        done = set()
        if stamps.is_file():
            done = set(read_timestamps(stamps))
        done = {i for i in done if (root / name / PARTS / f"{frame_name(i)}.npy").is_file()}
        skipped += len(done)
        tasks += [(s, f) for f in range(frames_per_seq) if f not in done]
    writers: dict[int, SequenceWriter] = {}
    remaining = {s: sum(1 for t in tasks if t[0] == s) for s in mine}

    def results() -> Iterator:
        if workers == 1 or len(tasks) <= 1:
            _init_worker(cfg, seed, frames_per_seq, threads=os.cpu_count() or 1)
            yield from map(_render_task, tasks)
            return
        ctx = multiprocessing.get_context("spawn")  # fork would copy numba's thread pool state
        threads = max(1, (os.cpu_count() or 1) // workers)
        with ctx.Pool(workers, initializer=_init_worker, initargs=(cfg, seed, frames_per_seq, threads)) as pool:
            yield from pool.imap(_render_task, tasks, chunksize=1)

    bar = tqdm(total=len(tasks), desc=f"synth {preset}", unit=" sample", disable=not progress, dynamic_ncols=True)
    try:
        for s in mine:  # sequences whose samples are all there but not their events file (killed while finishing)
            if remaining[s] == 0 and not sequence_complete(root, sequence_name(s)):
                eng = SequenceEngine(cfg, seed, s, frames_per_seq)
                _finish_sequence(_sequence_writer(root, eng, sequence_name(s)), frames_per_seq, cfg.width, cfg.height)
        for seq, frame, sample in results():
            name = sequence_name(seq)
            if seq not in writers:
                writers[seq] = _sequence_writer(root, SequenceEngine(cfg, seed, seq, frames_per_seq), name)
            w = writers[seq]
            _save_part(w.dir / PARTS / f"{frame_name(frame)}.npy", sample.events)
            w.add_sample(frame, sample.rgb, sample.sparse, sample.gt, sample.timestamp_us, motion=sample.motion,
                         instance=sample.instance, lidar_motion=sample.lidar_motion)
            remaining[seq] -= 1
            if remaining[seq] == 0:
                _finish_sequence(w, frames_per_seq, cfg.width, cfg.height)
                del writers[seq]
            bar.update(1)
    finally:
        bar.close()
    finished = finish_if_complete(root, params)
    return {"written": len(tasks), "skipped": skipped, "finished": int(finished)}


def merge_datasets(out: str | os.PathLike, sources: list[str | os.PathLike]) -> dict[str, int]:
    """Copy the complete sequences of shard folders into ``out`` (same generator parameters)."""
    if not sources:
        raise EventDCError("merge needs at least one source folder")
    params = None
    for src in sources:
        p = Path(src) / PARAMS_FILE
        if not p.is_file():
            raise EventDCError(f"no {PARAMS_FILE}: not a folder written by 'eventdc synth'", src)
        these = read_yaml(p) or {}
        if params is None:
            params = these
        elif _params_diff(these, params):
            raise EventDCError("was generated with other parameters than " + str(sources[0]) + " ("
                               + "; ".join(_params_diff(these, params)[:3]) + ")", src)
    root = Path(out)
    claim_folder(root, params)
    copied = skipped = 0
    for src in sources:
        src = Path(src)
        if src.resolve() == root.resolve():
            continue
        for i in sequence_indices(params):
            name = sequence_name(i)
            if not sequence_complete(src, name):
                continue
            if sequence_complete(root, name):
                skipped += 1
                continue
            if (root / name).exists():
                raise EventDCError(f"holds a partly written {name}; finish it (rerun 'eventdc synth' with the same "
                                   "arguments) or remove it, then merge again", root)
            tmp = root / f".{name}.merge"
            shutil.rmtree(tmp, ignore_errors=True)
            shutil.copytree(src / name, tmp)
            os.replace(tmp, root / name)
            copied += 1
    finished = finish_if_complete(root, params)
    return {"copied": copied, "skipped": skipped, "finished": int(finished)}

