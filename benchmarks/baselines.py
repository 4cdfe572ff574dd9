"""Parameters, MACs and CPU latency of every baseline (paper size and CPU size) next to EventDC.

Run (the timing run takes the shared benchmark lock):

    flock /tmp/eventdc/bench.lock .venv/bin/python benchmarks/baselines.py --write-docs

Parameters; MACs by ``eventdc.bench.count_macs`` (``torch.utils.flop_counter``: convolutions and
matrix products only, so the propagation steps of the SPNs, the DIL, SigNet's densification and
scan rounds, and the numpy/OpenCV methods are not counted); the median forward latency of batch 1 at
``--size`` on ``eventdc.runtime.batch.synthetic_batch`` inputs. Unlike ``eventdc bench latency``, which times
one model after the other, the models are timed *interleaved*: each of ``--rounds`` rounds runs every
model once, so load from other processes on a shared machine falls on all models alike and the
"× eventdc-tiny" ratios stay comparable.
``--write-docs`` replaces the generated table in docs/baselines.md (atomically).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import torch

from eventdc.bench import count_macs, parse_size
from eventdc.runtime.batch import synthetic_batch

LOAD_AT_START = os.getloadavg()[0]  # at import, before this script loads the machine itself
from eventdc.errors import EventDCError
from eventdc.io import write_text

METHODS = ["s2d", "cspn", "nlspn", "dyspn", "fusionnet", "rignet", "ognidc", "lpnet", "signet"]
NON_LEARNED = ["nearest", "linear", "ipbasic"]
REFERENCE = ["eventdc-tiny", "eventdc"]
DOC = Path(__file__).resolve().parents[1] / "docs" / "baselines.md"
BEGIN, END = "<!-- baselines-table:begin -->", "<!-- baselines-table:end -->"


def table(rows: list[dict], reference: str = "eventdc-tiny") -> str:
    """Markdown: one row per model with its latency as a multiple of ``reference``'s."""
    ref = next((r["latency_ms"] for r in rows if r["model"] == reference), None)
    if ref is None:
        raise EventDCError(f"reference model {reference!r} was not measured")
    lines = [f"| model | params (M) | MACs (G) | CPU latency (ms) | × {reference} |", "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['model']} | {r['params'] / 1e6:.2f} | {r['macs'] / 1e9:.2f} | {r['latency_ms']:.1f} | "
                     f"{r['latency_ms'] / ref:.2f} |")
    return "\n".join(lines)


def interleaved_rows(names: list[str], width: int, height: int, rounds: int) -> list[dict]:
    """Params, MACs and median latency (ms) per model, timed round-robin after one warm-up pass each."""
    from tqdm import tqdm

    from eventdc.models import build_model

    torch.manual_seed(0)
    inputs = synthetic_batch(width, height)
    models = {n: build_model(n).eval() for n in names}
    rows = {n: {"model": n, "params": sum(p.numel() for p in m.parameters()), "macs": count_macs(m, inputs)}
            for n, m in models.items()}
    times: dict[str, list[float]] = {n: [] for n in names}
    with torch.no_grad():
        for m in models.values():  # warm-up outside the flop counter (kernel selection, caches)
            m(inputs)
        for _ in tqdm(range(rounds), desc="rounds"):
            for n, m in models.items():
                tic = time.perf_counter()
                m(inputs)
                times[n].append((time.perf_counter() - tic) * 1000.0)
    for n in names:
        rows[n]["latency_ms"] = statistics.median(times[n])
    return [rows[n] for n in names]


def replace_generated(text: str, block: str) -> str:
    if BEGIN not in text or END not in text:
        raise EventDCError(f"markers {BEGIN} / {END} not found", DOC)
    head, rest = text.split(BEGIN, 1)
    return head + BEGIN + "\n" + block + "\n" + END + rest.split(END, 1)[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="320x256", help="WIDTHxHEIGHT")
    ap.add_argument("--rounds", type=int, default=5, help="timed passes per model (interleaved)")
    ap.add_argument("--threads", type=int, default=0, help="torch threads (0 = torch's default)")
    ap.add_argument("--models", nargs="*", help="only these methods (default: all)")
    ap.add_argument("--write-docs", action="store_true", help=f"update the table in {DOC.name}")
    args = ap.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    width, height = parse_size(args.size)
    methods = args.models or METHODS
    names = [n for m in methods for n in (m, f"{m}-cpu")] + NON_LEARNED + REFERENCE
    rows = interleaved_rows(names, width, height, args.rounds)
    shown_args = argv if argv is not None else sys.argv[1:]
    block = "\n".join([
        "Command: `flock /tmp/eventdc/bench.lock .venv/bin/python benchmarks/baselines.py"
        + "".join(" " + a for a in shown_args) + "`",
        f"Machine: 2-core x86_64 CPU, no GPU ({platform.machine()}, {os.cpu_count()} cores, "
        f"{torch.get_num_threads()} torch threads, torch {torch.__version__}), load average "
        f"{LOAD_AT_START:.1f} at the start (1 min). Date: {time.strftime('%Y-%m-%d %H:%M', time.gmtime())} UTC. "
        f"Input {width}×{height}, batch 1, median of {args.rounds} "
        f"interleaved forward passes per model after one warm-up; absolute latencies depend on the load "
        f"and may be rerun later, the ratios are the comparable figure.",
        "",
        table(rows),
    ])
    print(block)
    if args.write_docs:
        write_text(DOC, replace_generated(DOC.read_text(), block))
        print(f"wrote {DOC}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
