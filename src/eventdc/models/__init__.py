"""Models: EventDC and its variants, the baselines, and the registry that builds them by name.

Importing this package registers the built-in models (the modules below register at import), so
``build_model`` knows them however it was imported. Shipped weights: :mod:`eventdc.pretrained`.
"""
from eventdc.models.registry import build_model, list_models, register_model
from eventdc.models import baselines, eventdc  # noqa: E402,F401  (importing them registers their models)
from eventdc.models.baselines.classical import nearest_fill  # noqa: E402

__all__ = ["build_model", "list_models", "register_model", "nearest_fill"]
