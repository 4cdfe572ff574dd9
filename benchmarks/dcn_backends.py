"""An EventDC model's training step and inference with each deformable-conv backend, side by side.

Run: ``.venv/bin/python benchmarks/dcn_backends.py [--model eventdc-tiny] [--crop 128x128]
[--batch 4] [--size 320x256] [--threads N] [--rounds 8]``

Prints, per backend of ``eventdc.ops`` (the pure-PyTorch "torch" and "numba", the default):
- the median time of one training step (forward, an L1 loss, backward, AdamW step) at ``--batch``
  random ``--crop`` inputs, as ``eventdc train`` runs on CPU;
- the median time of one inference forward (batch 1, ``--size``, no grad);
and each as a ratio to the "torch" backend. Rounds alternate the backends (the first two rounds
are warm-up), on the same model, weights and inputs, so that a burst of load on a shared machine
hits both. ``--threads`` sets torch's thread count (the numba backend uses as many workers).
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from eventdc.bench import parse_size
from eventdc.runtime.batch import synthetic_batch
from eventdc.models import build_model
from eventdc.ops import get_default_backend, set_default_backend
from eventdc.runtime.device import cpu_name

BACKENDS = ("torch", "numba")
WARMUP_ROUNDS = 2


def _ms(fn) -> float:
    start = time.perf_counter()
    fn()
    return (time.perf_counter() - start) * 1e3


def run(model_name: str, crop: tuple[int, int], batch: int, size: tuple[int, int], rounds: int) -> dict:
    """Median training-step and inference times (ms) per backend."""
    torch.manual_seed(0)
    model = build_model(model_name)
    train_batch = synthetic_batch(*crop, batch=batch)
    infer_batch = synthetic_batch(*size, batch=1)
    optimizer = torch.optim.AdamW(model.parameters(), lr=1e-4)

    def train_step():
        model.train()
        loss = (model(train_batch)["pred"] - train_batch["sparse"]).abs().mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    def infer():
        model.eval()
        with torch.no_grad():
            model(infer_batch)

    times: dict[str, list[float]] = {}
    previous = get_default_backend()
    try:
        for round_index in range(rounds + WARMUP_ROUNDS):
            for backend in BACKENDS:
                set_default_backend(backend)
                step, forward = _ms(train_step), _ms(infer)
                if round_index >= WARMUP_ROUNDS:
                    times.setdefault(f"{backend}_train", []).append(step)
                    times.setdefault(f"{backend}_infer", []).append(forward)
    finally:
        set_default_backend(previous)
    return {key: statistics.median(values) for key, values in times.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--model", default="eventdc-tiny")
    parser.add_argument("--crop", default="128x128", help="training input WIDTHxHEIGHT")
    parser.add_argument("--batch", type=int, default=4, help="training batch size")
    parser.add_argument("--size", default="320x256", help="inference input WIDTHxHEIGHT (batch 1)")
    parser.add_argument("--threads", type=int, default=torch.get_num_threads())
    parser.add_argument("--rounds", type=int, default=8)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    crop, size = parse_size(args.crop), parse_size(args.size)
    result = run(args.model, crop, args.batch, size, args.rounds)
    print(f"# {args.model}, torch {torch.__version__}, torch threads: {args.threads}, "
          f"{cpu_name()}; median of {args.rounds} rounds after {WARMUP_ROUNDS}")
    print(f"| DCN backend | train step ms (batch {args.batch}, {args.crop}) | × torch | "
          f"inference ms (batch 1, {args.size}) | × torch |")
    print("|---|---|---|---|---|")
    for backend in BACKENDS:
        train, infer = result[f"{backend}_train"], result[f"{backend}_infer"]
        print(f"| {backend} | {train:.1f} | {train / result['torch_train']:.2f} | {infer:.1f} | "
              f"{infer / result['torch_infer']:.2f} |")


if __name__ == "__main__":
    main()
