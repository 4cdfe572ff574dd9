"""Beside the Trainer: torchrun process groups, the resumable sampler, and the ranks' checks.

``train.batch_size`` is the *global* batch; under ``torchrun --nproc_per_node N`` each process takes
1/N of it (gloo on CPU, nccl on GPU, a :class:`ResumableSampler`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import torch
import torch.distributed as dist
from torch import nn
from torch.utils.data import DistributedSampler

from eventdc.errors import EventDCError
from eventdc.runtime.device import resolve_device


@dataclass
class Dist:
    rank: int = 0
    world: int = 1
    local_rank: int = 0

    @property
    def enabled(self) -> bool:
        return self.world > 1

    @property
    def main(self) -> bool:
        return self.rank == 0


def setup_distributed(device_name: str) -> tuple[Dist, torch.device]:
    """Join the torchrun process group if there is one (WORLD_SIZE > 1)."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    info = Dist(int(os.environ.get("RANK", "0")), world, int(os.environ.get("LOCAL_RANK", "0")))
    device = resolve_device(device_name, info.local_rank)
    if info.enabled and not dist.is_initialized():
        if device.type == "cuda":
            torch.cuda.set_device(device)
        dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
    return info, device


def gather(obj: Any, info: Dist) -> list[Any]:
    """``obj`` of every rank, in rank order (collective: every rank must call it)."""
    if not info.enabled:
        return [obj]
    out: list[Any] = [None] * info.world
    dist.all_gather_object(out, obj)
    return out


def check_ranks_agree(model: nn.Module, device: torch.device) -> float:
    """DDP keeps every rank's weights equal; verify it (a silent divergence would be a bug). Returns
    the largest difference (0.0), after raising if it is not 0."""
    diff = torch.zeros((), device=device)
    for p in model.state_dict().values():
        if p.dtype.is_floating_point:
            ref = p.detach().clone()
            dist.broadcast(ref, 0)
            diff = torch.maximum(diff, (ref - p.detach()).abs().max())
    dist.all_reduce(diff, op=dist.ReduceOp.MAX)
    if float(diff) != 0.0:
        raise EventDCError(f"DDP ranks ended with different weights (max diff {float(diff):g})")
    return float(diff)


class ResumableSampler(DistributedSampler):
    """DistributedSampler that can start mid-epoch (after ``start`` of this rank's samples).

    It yields ``(epoch, index)``: with persistent worker processes, ``EpochIndexed`` then sets the
    epoch in the worker's copy of the dataset (its augmentation depends on it).
    """

    def __init__(self, dataset, num_replicas: int, rank: int, seed: int):
        super().__init__(dataset, num_replicas=num_replicas, rank=rank, shuffle=True, seed=seed,
                         drop_last=True)
        self.start = 0

    def __iter__(self):
        return iter([(self.epoch, i) for i in list(super().__iter__())[self.start:]])

    def __len__(self) -> int:
        return self.num_samples - self.start


class EpochIndexed(torch.utils.data.Dataset):
    """``dataset[(epoch, index)]`` = ``dataset[index]`` with the augmentation of that epoch."""

    def __init__(self, dataset):
        self.dataset = dataset

    def __len__(self) -> int:
        return len(self.dataset)

    def __getitem__(self, item: tuple[int, int]):
        epoch, index = item
        if hasattr(self.dataset, "set_epoch"):
            self.dataset.set_epoch(epoch)
        return self.dataset[index]
