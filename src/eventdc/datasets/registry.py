"""Dataset registry: ``build_dataset(name, **kwargs)``."""

from __future__ import annotations

from typing import Callable

from eventdc.checks import check_options
from eventdc.errors import EventDCError

_DATASETS: dict[str, Callable] = {}


def register_dataset(name: str) -> Callable:
    def deco(cls):
        if name in _DATASETS:
            raise EventDCError(f"dataset {name!r} registered twice")
        _DATASETS[name] = cls
        return cls
    return deco


def dataset_factory(name: str) -> Callable:
    """The class (or factory) registered as ``name``; an unknown name is refused."""
    if name not in _DATASETS:
        raise EventDCError(f"unknown dataset {name!r} (registered: {', '.join(sorted(_DATASETS))})")
    return _DATASETS[name]


def build_dataset(name: str, /, **kwargs):
    """The registered dataset ``name``. Options it does not take, or of the wrong type, are refused
    (EventDCError); an error inside the dataset's own code is raised as it is."""
    factory = dataset_factory(name)
    check_options(factory, kwargs, f"dataset {name!r}", "check data.options")
    return factory(**kwargs)


def list_datasets() -> list[str]:
    return sorted(_DATASETS)
