"""Parameters, MACs and CPU latency of every baseline (paper size and CPU size) next to EventDC.

Run (the timing run takes the shared benchmark lock):

    flock /tmp/eventdc/bench.lock .venv/bin/python benchmarks/baselines.py --write-docs

Rows come from ``eventdc.bench.measure`` (the ``eventdc bench latency`` machinery): parameters, MACs
from ``torch.utils.flop_counter`` (convolutions and matrix products only: the propagation steps of
the SPNs, the DIL and the numpy/OpenCV methods are not counted), and the median forward latency of
batch 1 at ``--size``, all in this one process, so the "× eventdc-tiny" ratios compare like with like.
``--write-docs`` replaces the generated table in docs/baselines.md (atomically).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import torch

from eventdc.bench import format_table, parse_size, run_all
from eventdc.errors import EventDCError
from eventdc.io import write_text

METHODS = ["s2d", "cspn", "nlspn", "dyspn", "fusionnet", "rignet", "ognidc", "lpnet"]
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


def replace_generated(text: str, block: str) -> str:
    if BEGIN not in text or END not in text:
        raise EventDCError(f"markers {BEGIN} / {END} not found", DOC)
    head, rest = text.split(BEGIN, 1)
    return head + BEGIN + "\n" + block + "\n" + END + rest.split(END, 1)[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="320x256", help="WIDTHxHEIGHT")
    ap.add_argument("--runs-paper", type=int, default=3, help="timed runs for paper-size models")
    ap.add_argument("--runs-cpu", type=int, default=10, help="timed runs for CPU-size and non-learned models")
    ap.add_argument("--models", nargs="*", help="only these methods (default: all)")
    ap.add_argument("--write-docs", action="store_true", help=f"update the table in {DOC.name}")
    args = ap.parse_args(argv)
    width, height = parse_size(args.size)
    methods = args.models or METHODS
    cpu_names = [f"{m}-cpu" for m in methods] + NON_LEARNED + ["eventdc-tiny"]
    paper_names = methods + ["eventdc"]
    rows = {}
    for names, runs in ((cpu_names, args.runs_cpu), (paper_names, args.runs_paper)):
        for r in run_all(names, [(width, height)], ["torch"], isolate=False, runs=runs, warmup=1):
            rows[r["model"]] = r
    order = [n for m in methods for n in (m, f"{m}-cpu")] + NON_LEARNED + REFERENCE
    ordered = [rows[n] for n in order]
    block = "\n".join([
        f"Command: `flock /tmp/eventdc/bench.lock .venv/bin/python benchmarks/baselines.py"
        f"{''.join(' ' + a for a in (argv if argv is not None else sys.argv[1:]))}`",
        f"Machine: 2-core x86_64 CPU, no GPU ({platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, {torch.get_num_threads()} torch threads, torch {torch.__version__}). "
        f"Date: {time.strftime('%Y-%m-%d')}. Input {width}×{height}, batch 1; median of "
        f"{args.runs_cpu} (CPU size, non-learned) or {args.runs_paper} (paper size) forward passes after "
        f"one warm-up. The machine is shared, so latencies may be rerun later.",
        "",
        table(ordered),
    ])
    print(block)
    print()
    print(format_table(ordered))
    if args.write_docs:
        write_text(DOC, replace_generated(DOC.read_text(), block))
        print(f"wrote {DOC}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
