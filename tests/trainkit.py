"""Shared helpers for the train/eval/infer/export/bench tests: a tiny registered model and toy data.

``trainkit-net`` is a two-layer conv net that follows the model contract (dict in, ``pred`` out,
H and W multiples of 32). Configs name this module in ``imports``, so torchrun workers register it too.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
import torch.nn.functional as F
from torch import nn

from eventdc.errors import EventDCError
from eventdc.models.registry import _MODELS, register_model

TEST_MODEL = "trainkit-net"
TINY = "eventdc-tiny"



class TrainkitNet(nn.Module):
    def __init__(self, width: int = 8, event_channels: int = 5, batch_norm: bool = False):
        super().__init__()
        self.conv1 = nn.Conv2d(3 + 1 + event_channels, width, 3, padding=1)
        self.norm = nn.BatchNorm2d(width) if batch_norm else nn.Identity()
        self.conv2 = nn.Conv2d(width, 1, 3, padding=1)
        self.size_multiple = 32

    def forward(self, batch: dict) -> dict:
        rgb, sparse, events = batch["rgb"], batch["sparse"], batch["events"]
        H, W = rgb.shape[-2:]
        if H % 32 or W % 32:
            raise EventDCError(f"input {W}x{H}: H and W must be multiples of 32")
        x = torch.cat([rgb, sparse / 10.0, events], 1)
        # Depth around 10 m at init, so the loss starts high and falls quickly.
        return {"pred": 10.0 * F.softplus(self.conv2(torch.relu(self.norm(self.conv1(x)))) + 0.5)}


if TEST_MODEL not in _MODELS:
    register_model(TEST_MODEL, "test-only two-layer conv net")(lambda **kw: TrainkitNet(**kw))


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    """Tests check behaviour, not speed: one torch and one numba thread avoid OpenMP oversubscription
    (on a shared 2-core machine, two spinning threads per process made eventdc-tiny many times slower)."""
    import numba

    threads = torch.get_num_threads(), numba.get_num_threads()
    torch.set_num_threads(1)
    numba.set_num_threads(1)
    yield
    torch.set_num_threads(threads[0])
    numba.set_num_threads(threads[1])


def toy_dataset(root: Path, frames: int = 4, width: int = 64, height: int = 64) -> Path:
    """A small toy dataset (the moving box) written once per path."""
    from eventdc.synth.toy import ToySceneConfig, write_toy_dataset

    if not (root / "meta.yaml").is_file():
        write_toy_dataset(root, num_frames=frames, cfg=ToySceneConfig(
            width=width, height=height, box_size_px=(16, 16), event_window_us=5000, event_rate_hz=1000.0))
    return root


def tiny_config(data: Path, out: Path, **sections) -> dict:
    """A resolved config for a fast CPU run of ``trainkit-net`` on ``data``."""
    from eventdc.config import load_config

    overrides = [f"imports=[trainkit]", f"model.name={TEST_MODEL}", f"data.root={data}", f"out_dir={out}",
                 "data.crop=[32,32]", "train.steps=6", "train.batch_size=2", "train.log_every=1",
                 "train.ckpt_every=2", "train.val_every=3", "train.image_every=3", "val.max_samples=2",
                 "optim.lr=0.01", "schedule.initial_lr=0.001", "schedule.final_lr=0.001", "threads=1"]
    overrides += [f"{k}={v}" for k, v in sections.items()]
    return load_config(None, overrides)


def tiny_checkpoint(base: Path, model: str = TEST_MODEL, **overrides) -> Path:
    """``last.pt`` of a 2-step run of ``model`` on the toy data, trained once per ``base``."""
    from eventdc.train import Trainer

    data = toy_dataset(base / "trainkit_toy")
    out = base / f"trainkit_run_{model}"
    last = out / "checkpoints" / "last.pt"
    if not last.is_file():
        settings = {"model.name": model, "train.steps": 2, "train.val_every": 100, "train.image_every": 100}
        if model != TEST_MODEL:  # EventDC's encoders stride by 32: train on the whole 64x64 frames
            settings.update({"data.crop": "[64,64]", "optim.lr": 1e-3})
        if model == TINY:  # as its configs read the data: each point's instant for the deskew
            settings["data.options"] = "{point_times: true}"
        cfg = tiny_config(data, out, **{**settings, **overrides})
        Trainer(cfg, progress=False).run()
    return last
