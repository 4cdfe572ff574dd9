"""Model registry: every learned model and baseline is built by name.

A registered factory takes keyword overrides and returns an ``nn.Module`` whose ``forward`` takes the
sample dict (``rgb`` B×3×H×W in [0, 1], ``sparse`` B×1×H×W in m, ``events`` B×C×H×W, ``K`` B×3×3)
and returns a dict holding at least ``pred`` (B×1×H×W, m). ``build_model`` records the name and the
overrides on the module (``model.eventdc_spec``), and a model's ``resolved_options`` when it has them
(every option of a preset, its own values included), so a checkpoint can rebuild it exactly even
after the preset changes.
"""

from __future__ import annotations

from typing import Any, Callable

from torch import nn

from eventdc.checks import check_options
from eventdc.errors import EventDCError

_MODELS: dict[str, Callable[..., nn.Module]] = {}
_OPTIONS: dict[str, Callable] = {}
_DESCRIPTIONS: dict[str, str] = {}


def register_model(name: str, description: str = "", options: Callable | None = None) -> Callable:
    """Decorator: ``@register_model("eventdc-tiny")`` on a factory ``fn(**overrides) -> nn.Module``.

    ``options``: the function, class or dataclass whose parameters are the overrides the model takes
    (default: the factory's own); :func:`build_model` checks them against it before building.
    """
    def deco(factory: Callable[..., nn.Module]) -> Callable[..., nn.Module]:
        if name in _MODELS:
            raise EventDCError(f"model {name!r} registered twice")
        _MODELS[name] = factory
        _OPTIONS[name] = options or factory
        _DESCRIPTIONS[name] = description or (factory.__doc__ or "").strip().split("\n")[0]
        return factory
    return deco


def build_model(name: str, /, **overrides: Any) -> nn.Module:
    """Build a registered model. An unknown name, an override the model does not take or of the wrong
    type is refused (EventDCError); an error inside the model's own code is raised as it is."""
    if name not in _MODELS:
        raise EventDCError(f"unknown model {name!r} (registered: {', '.join(sorted(_MODELS))})")
    check_options(_OPTIONS[name], overrides, f"model {name!r}")
    model = _MODELS[name](**overrides)
    model.eventdc_spec = {"name": name, "overrides": dict(overrides)}
    resolved = getattr(model, "resolved_options", None)
    if resolved is not None:  # every option, preset values included, so a later preset change keeps it
        model.eventdc_spec["resolved"] = dict(resolved)
    return model


def option_defaults(name: str) -> dict[str, Any]:
    """The defaults of a registered model's dataclass options (empty for a plain factory): what an option
    meant before it existed, for checkpoints whose recorded options predate it."""
    import dataclasses

    options = _OPTIONS.get(name)
    if not dataclasses.is_dataclass(options):
        return {}
    return {f.name: f.default for f in dataclasses.fields(options) if f.default is not dataclasses.MISSING}


def list_models() -> dict[str, str]:
    """Registered model names and their one-line descriptions."""
    return {name: _DESCRIPTIONS[name] for name in sorted(_MODELS)}
