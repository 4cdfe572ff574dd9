"""Models: EventDC and its variants, the baselines, and the registry that builds them by name."""
from eventdc.models.registry import build_model, list_models, register_model
from eventdc.models.baselines.classical import nearest_fill
from eventdc.pretrained import list_pretrained, load_pretrained

__all__ = ["build_model", "list_models", "register_model", "nearest_fill", "list_pretrained", "load_pretrained"]
