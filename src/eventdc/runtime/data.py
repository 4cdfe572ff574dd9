"""Datasets from a ``data`` config section, and the DataLoaders that read them."""

from __future__ import annotations

import inspect
from typing import Any

import torch
from torch.utils.data import DataLoader

from eventdc.errors import EventDCError
from eventdc.runtime.device import set_threads


def _worker_init(_: int) -> None:
    set_threads(1)  # torch already runs one thread per loader worker; numba would use every core


def make_loader(dataset, batch_size: int, num_workers: int = 0, sampler=None, drop_last: bool = False,
                pin_memory: bool = False, seed: int = 0) -> DataLoader:
    """A DataLoader whose workers (if any) are spawned, persistent processes.

    Spawned, not forked: numba's OpenMP layer (event representations) aborts a forked child.
    """
    workers = dict(multiprocessing_context="spawn", persistent_workers=True) if num_workers > 0 else {}
    return DataLoader(dataset, batch_size=batch_size, sampler=sampler, shuffle=False, drop_last=drop_last,
                      num_workers=num_workers, pin_memory=pin_memory,
                      # Its own generator: creating an iterator must not draw from the global RNG.
                      generator=torch.Generator().manual_seed(seed),
                      worker_init_fn=_worker_init if num_workers > 0 else None, **workers)


def make_dataset(data: dict, split: str, augment=None, seed: int = 0):
    """A registered dataset from the ``data`` config section; an empty split is refused."""
    from eventdc.datasets import build_dataset
    from eventdc.datasets.registry import dataset_factory

    name = data["dataset"]
    kwargs = dict(root=data["root"], split=split, augment=augment, seed=seed, **(data.get("options") or {}))
    factory = dataset_factory(name)
    if "representation" in inspect.signature(factory).parameters:
        kwargs["representation"] = data["representation"]
    dataset = build_dataset(name, **kwargs)
    if len(dataset) == 0:
        raise EventDCError(f"split {split!r} has no samples", data["root"])
    return dataset


def build_datasets(cfg: dict) -> tuple[Any, Any]:
    """(train, val or None) of a run config: the training split with the config's augmentation."""
    from eventdc.datasets import Augment

    data = cfg["data"]
    crop = data["crop"]
    if crop is not None and (not isinstance(crop, (list, tuple)) or len(crop) != 2):
        raise EventDCError(f"data.crop must be [height, width] or null, got {crop!r}")
    jitter = float(data["color_jitter"])
    augment = Augment(crop_size=tuple(int(c) for c in crop) if crop else None, hflip=bool(data["hflip"]),
                      brightness=jitter, contrast=jitter, saturation=jitter)
    train = make_dataset(data, data["train_split"], augment, cfg["seed"])
    val = make_dataset(data, data["val_split"]) if data["val_split"] else None
    return train, val


TRAINING_ONLY_OPTIONS = ("lidar_motion",)


def build_eval_dataset(root: str, split: str, data_config: dict | None = None):
    """The ``split`` of ``root``, read the way the checkpoint's data config says (default: eventdc)."""
    from eventdc.config import DEFAULTS

    data = {**DEFAULTS["data"], **(data_config or {}), "root": root}
    # Training targets that only the data engine writes: a checkpoint trained with them scores any data.
    options = {k: v for k, v in (data.get("options") or {}).items() if k not in TRAINING_ONLY_OPTIONS}
    return make_dataset({**data, "options": options}, split)
