"""Golden outputs of the shipped models: a fixed input stored in the repo and each model's output on it.

    python tests/golden.py          # rewrite tests/data/golden/ from the shipped weights

Run it only when the shipped weights change on purpose (``eventdc pretrained add``); the test
``test_golden.py`` then fails on any change to what EMA, LDF, a head or a baseline computes.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

FOLDER = Path(__file__).resolve().parent / "data" / "golden"
INPUT = FOLDER / "input.npz"
HEIGHT, WIDTH = 64, 96


def make_input() -> dict[str, np.ndarray]:
    """A street-like 64x96 sample: a ground plane and two boxes, LiDAR rows, events on the box edges."""
    rng = np.random.default_rng(2026)
    v, u = np.mgrid[0:HEIGHT, 0:WIDTH].astype(np.float32)
    depth = np.where(v > 20, 1.6 * 48.0 / np.maximum(v - 20, 1.0), 80.0).astype(np.float32)
    for u0, u1, v0, v1, d in ((10, 34, 18, 46, 8.0), (60, 84, 24, 40, 15.0)):
        box = (u >= u0) & (u < u1) & (v >= v0) & (v < v1)
        depth[box] = d
    rgb = np.stack([np.clip(128 + 60 * np.sin(u / 7 + c) + 1000 / depth, 0, 255) for c in range(3)], -1)
    rgb = (rgb + rng.normal(0, 4, rgb.shape)).clip(0, 255).astype(np.uint8)
    sparse = np.zeros_like(depth)
    rows = np.arange(22, HEIGHT, 3)
    sparse[rows] = depth[rows] * (rng.random((len(rows), WIDTH)) < 0.7)
    sparse[:, 18:30] = np.roll(sparse, 3, axis=1)[:, 18:30]  # a moving object's points, shifted
    edges = np.abs(np.diff(depth, axis=1, prepend=depth[:, :1])) > 1
    events = np.stack([edges * rng.choice([-1.0, 1.0], edges.shape) * (b + 1) / 5 for b in range(5)]).astype(np.float32)
    # A 10 Hz sweep that passes the image's left edge 40 ms and its right edge 15 ms before the image
    sparse_time = np.where(sparse > 0, -0.04 + 0.025 * u / (WIDTH - 1), 0.0).astype(np.float32)
    return {"rgb": rgb, "sparse": sparse.astype(np.float32), "events": events, "sparse_time": sparse_time}


def load_input() -> dict[str, torch.Tensor]:
    data = np.load(INPUT)
    return {"rgb": torch.from_numpy(data["rgb"]).permute(2, 0, 1)[None].float() / 255.0,
            "sparse": torch.from_numpy(data["sparse"])[None, None], "events": torch.from_numpy(data["events"])[None],
            "sparse_time": torch.from_numpy(data["sparse_time"])[None, None],
            "K": torch.tensor([[[48.0, 0.0, 47.5], [0.0, 48.0, 31.5], [0.0, 0.0, 1.0]]])}


def output_path(name: str) -> Path:
    return FOLDER / f"{name}.npy"


def predict(name: str) -> np.ndarray:
    from eventdc.pretrained import load_pretrained

    torch.manual_seed(0)
    with torch.no_grad():
        return load_pretrained(name)(load_input())["pred"][0, 0].numpy().astype(np.float32)


def main() -> int:
    from eventdc.io import atomic_path
    from eventdc.pretrained import list_pretrained

    FOLDER.mkdir(parents=True, exist_ok=True)
    with atomic_path(INPUT) as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **make_input())
    names = list_pretrained()
    for stale in FOLDER.glob("*.npy"):
        if stale.stem not in names:
            stale.unlink()
    for name in names:
        with atomic_path(output_path(name)) as tmp:
            with open(tmp, "wb") as f:
                np.save(f, predict(name))
        print(f"wrote {output_path(name)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
