"""Dataset registry: ``build_dataset(name, **kwargs)``."""

from __future__ import annotations

from typing import Callable

from eventdc.errors import EventDCError

_DATASETS: dict[str, Callable] = {}


def register_dataset(name: str) -> Callable:
    def deco(cls):
        if name in _DATASETS:
            raise EventDCError(f"dataset {name!r} registered twice")
        _DATASETS[name] = cls
        return cls
    return deco


def build_dataset(name: str, **kwargs):
    if name not in _DATASETS:
        raise EventDCError(f"unknown dataset {name!r} (registered: {', '.join(sorted(_DATASETS))})")
    return _DATASETS[name](**kwargs)


def list_datasets() -> list[str]:
    return sorted(_DATASETS)
