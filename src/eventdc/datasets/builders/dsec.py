"""``eventdc build dsec``: DSEC sequences with disparity GT -> eventdc layout.

Each disparity frame becomes a sample through :class:`eventdc.datasets.dsec.DsecSequence`
(GT depth from the disparity and Q, the RGB moved into the chosen view, events rectified); the
event windows around the samples are written as the sequence's events.h5.
"""

from __future__ import annotations

import os
from pathlib import Path

from tqdm import tqdm

from eventdc.checks import add_window_argument, nonneg_int, positive_int
from eventdc.datasets.builders.common import (EventWindowStore, check_resume, finish_dataset, frame_keys,
                                              sequence_done)
from eventdc.datasets.dsec import DsecSequence, dsec_sequences
from eventdc.datasets.external import sparsify
from eventdc.datasets.layout import DatasetWriter, make_meta
from eventdc.errors import EventDCError


def build_dsec(root: str | os.PathLike, out: str | os.PathLike, split: str = "train", view: str = "event",
               sparse: str = "random:5000", window_us: tuple[int, int] = (-15000, 15000),
               sequences: list[str] | None = None, out_split: str = "train", seed: int = 0,
               every: int = 1, max_samples: int | None = None) -> dict:
    """Convert the DSEC sequences under ``root`` (``root/split`` if present); resumes after a kill."""
    import numpy as np

    lo, hi = (int(v) for v in window_us)
    if hi <= lo:
        raise EventDCError(f"event window must end after it starts, got {window_us}")
    sparsify(np.zeros((1, 1), np.float32), sparse, np.random.default_rng(0))
    paths = dsec_sequences(root, split)
    if sequences:
        paths = [p for p in paths if p.name in set(sequences)]
        if not paths:
            raise EventDCError(f"none of the sequences {sequences} found", root)
    seqs = [DsecSequence(p, view) for p in paths]
    sizes = {(s.width, s.height) for s in seqs}
    if len(sizes) > 1:
        raise EventDCError(f"sequences differ in image size {sorted(sizes)}", root)
    width, height = sizes.pop()
    plans = {s.name: [i for i in range(len(s)) if i % max(1, every) == 0][:max_samples] for s in seqs}
    total = sum(len(v) for v in plans.values())
    written = 0
    with tqdm(total=total, desc="dsec", unit=" samples") as bar:
        for seq in seqs:
            params = {"builder": "dsec", "root": str(Path(root).resolve()), "sequence": seq.name, "view": view,
                      "sparse": sparse, "window_us": [lo, hi], "seed": int(seed), "every": int(every),
                      "max_samples": max_samples}
            meta = make_meta("dsec", width, height, (lo, hi), sensors={seq.name: f"DSEC, {view} view"},
                             generator={seq.name: params})
            writer = DatasetWriter(out, meta).sequence(seq.name, seq.K)
            check_resume(writer.dir, params)
            indices = plans[seq.name]
            if not sequence_done(writer):
                store = EventWindowStore(writer.dir)
                with seq.events_file() as events:
                    for i in indices:
                        if writer.has_sample(i):
                            bar.update(1)
                            continue
                        s = seq.sample(i, (lo, hi), sparse, seed, events)
                        store.save(i, s["timestamp_us"] + lo, s["timestamp_us"] + hi, s["events"])
                        writer.add_sample(i, s["rgb"], s["sparse"], s["gt"], s["timestamp_us"])
                        written += 1
                        bar.update(1)
                store.finish(writer, width, height)
            else:
                bar.update(len(indices))
            finish_dataset(out, meta, seq.name, out_split, frame_keys(seq.name, indices))
    return {"samples": total, "written": written, "sequences": len(seqs)}


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("dsec", help="DSEC (events, images, disparity GT) -> eventdc layout",
                              description="DSEC (events, images, disparity GT) -> an eventdc-layout dataset.")
    p.add_argument("--root", required=True, help="DSEC root (holding train/SEQ/... or SEQ/...)")
    p.add_argument("--out", required=True, help="output dataset folder (created; a rerun resumes it)")
    p.add_argument("--split", default="train", help="DSEC sub-folder to read (default train)")
    p.add_argument("--view", default="event", choices=("event", "image"),
                   help="the camera whose pixel grid the dataset uses (default event)")
    p.add_argument("--sparse", default="random:5000", help="sparse input from the GT: random:N points, rows:K "
                                                           "(every K-th row) or all (default random:5000)")
    add_window_argument(p)
    p.add_argument("--sequences", nargs="+", help="only these DSEC sequences (default: all)")
    p.add_argument("--out-split", default="train", help="split of the output dataset (train, val, test)")
    p.add_argument("--every", type=positive_int, default=1, help="keep every n-th frame (default 1)")
    p.add_argument("--max-samples", type=positive_int, help="at most this many samples per sequence")
    p.add_argument("--seed", type=nonneg_int, default=0, help="seed of the random sparse points (default 0)")
    p.set_defaults(func=_cmd)


def _cmd(args) -> int:
    from eventdc.io import check_output

    check_output(args.out, "--out", folder=True, datasets={"--root": args.root}, protect=False)
    stats = build_dsec(args.root, args.out, args.split, args.view, args.sparse, tuple(args.window_us),
                       args.sequences, args.out_split, args.seed, args.every, args.max_samples)
    print(f"{stats['samples']} samples in {stats['sequences']} sequences ({stats['written']} written now) "
          f"in {args.out}")
    return 0
