"""Model registry: every learned model and baseline is built by name.

A registered factory takes keyword overrides and returns an ``nn.Module`` whose ``forward`` takes the
sample dict (``rgb`` B×3×H×W in [0, 1], ``sparse`` B×1×H×W in m, ``events`` B×C×H×W, ``K`` B×3×3)
and returns a dict holding at least ``pred`` (B×1×H×W, m). ``build_model`` records the name and the
overrides on the module (``model.eventdc_spec``) so a checkpoint can rebuild it exactly.
"""

from __future__ import annotations

from typing import Any, Callable

from torch import nn

from eventdc.errors import EventDCError

_MODELS: dict[str, Callable[..., nn.Module]] = {}
_DESCRIPTIONS: dict[str, str] = {}


def register_model(name: str, description: str = "") -> Callable:
    """Decorator: ``@register_model("eventdc-tiny")`` on a factory ``fn(**overrides) -> nn.Module``."""
    def deco(factory: Callable[..., nn.Module]) -> Callable[..., nn.Module]:
        if name in _MODELS:
            raise EventDCError(f"model {name!r} registered twice")
        _MODELS[name] = factory
        _DESCRIPTIONS[name] = description or (factory.__doc__ or "").strip().split("\n")[0]
        return factory
    return deco


def build_model(name: str, **overrides: Any) -> nn.Module:
    """Build a registered model; unknown names and unknown override keys are refused."""
    _import_builtin_models()
    if name not in _MODELS:
        raise EventDCError(f"unknown model {name!r} (registered: {', '.join(sorted(_MODELS))})")
    try:
        model = _MODELS[name](**overrides)
    except TypeError as exc:  # an override the factory does not take
        raise EventDCError(f"model {name!r}: {exc}") from None
    model.eventdc_spec = {"name": name, "overrides": dict(overrides)}
    return model


def list_models() -> dict[str, str]:
    """Registered model names and their one-line descriptions."""
    _import_builtin_models()
    return {name: _DESCRIPTIONS[name] for name in sorted(_MODELS)}


def _import_builtin_models() -> None:
    # Registration happens at import; importing here keeps ``build_model`` usable on its own.
    import eventdc.models.eventdc  # noqa: F401
    import eventdc.models.baselines  # noqa: F401
