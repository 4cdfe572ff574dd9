from eventdc.models.baselines.classical import nearest_fill

__all__ = ["nearest_fill"]
