"""The torch Dataset over the eventdc layout: one dict per sample (NLSPN style)."""

from __future__ import annotations

import os
from typing import Callable

import numpy as np
import torch
from torch.utils.data import Dataset

from eventdc.datasets.layout import EventDCLayout
from eventdc.datasets.registry import register_dataset
from eventdc.datasets.transforms import EventGrid, represent_events
from eventdc.events.representations import Representation, make_representation


@register_dataset("eventdc")
class EventDCDataset(Dataset):
    """Samples of one split as tensors.

    Keys: ``rgb`` 3xHxW float in [0, 1]; ``sparse``, ``gt`` 1xHxW metres (0 = none); ``valid``
    1xHxW bool (gt > 0); ``motion`` 1xHxW float (zeros when the dataset has no masks); ``events``
    CxHxW from ``representation``; ``K`` 3x3; ``meta`` (sequence, index, timestamp_us); and
    with ``point_times=True``, ``sparse_time`` 1xHxW s (each LiDAR point's instant relative to the
    image) when the dataset's calibration has a ``lidar_sweep``; with ``lidar_motion=True``,
    ``lidar_motion`` 2xHxW px (each LiDAR point's image motion from its capture to the image instant:
    the deskew target, written by the data engine).
    ``augment(sample, rng)`` acts on the raw sample; its rng depends only on (seed, epoch, index),
    so results do not depend on worker count.
    """

    def __init__(self, root: str | os.PathLike, split: str = "train",
                 representation: Representation | str | dict = "voxel",
                 augment: Callable | None = None, seed: int = 0, point_times: bool = False,
                 lidar_motion: bool = False):
        self.layout = EventDCLayout(root)
        self.samples = self.layout.split(split)
        if isinstance(representation, str):
            representation = make_representation(representation)
        elif isinstance(representation, dict):
            representation = make_representation(**representation)
        self.representation = representation
        self.augment = augment
        self.seed = seed
        self.point_times = point_times
        self.lidar_motion = lidar_motion
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __len__(self) -> int:
        return len(self.samples)

    def raw(self, index: int) -> dict:
        return self.layout.read_sample(self.samples[index], point_times=self.point_times,
                                       lidar_motion=self.lidar_motion)

    def __getitem__(self, index: int) -> dict:
        sample = represent_events(self.raw(index), self.representation)
        if self.augment is not None:
            sample = self.augment(sample, np.random.default_rng([self.seed, self.epoch, index]))
        return to_tensors(sample, self.representation)


def to_tensors(sample: dict, representation: Representation) -> dict:
    """Raw numpy sample -> the model's dict of tensors (events through ``represent_events``)."""
    H, W = sample["gt"].shape
    motion = sample.get("motion")
    events = sample["events"]
    if not isinstance(events, EventGrid):
        events = represent_events(sample, representation)["events"]
    events = events.tensor if isinstance(events, EventGrid) else representation(events, H, W)
    gt = torch.from_numpy(np.ascontiguousarray(sample["gt"], dtype=np.float32))[None]
    out = {
        "rgb": torch.from_numpy(np.ascontiguousarray(sample["rgb"].transpose(2, 0, 1))).float() / 255.0,
        "sparse": torch.from_numpy(np.ascontiguousarray(sample["sparse"], dtype=np.float32))[None],
        "gt": gt,
        "valid": gt > 0,
        "motion": (torch.zeros(1, H, W) if motion is None
                   else torch.from_numpy((np.asarray(motion) > 0).astype(np.float32))[None]),
        "events": events,
        "K": torch.from_numpy(np.asarray(sample["K"], dtype=np.float32)),
        "meta": {"sequence": sample["sequence"], "index": sample["index"], "timestamp_us": sample["timestamp_us"]},
    }
    if sample.get("sparse_time") is not None:
        out["sparse_time"] = torch.from_numpy(np.ascontiguousarray(sample["sparse_time"], dtype=np.float32))[None]
    if sample.get("lidar_motion") is not None:
        out["lidar_motion"] = torch.from_numpy(np.ascontiguousarray(sample["lidar_motion"].transpose(2, 0, 1),
                                                                    dtype=np.float32))
    return out
