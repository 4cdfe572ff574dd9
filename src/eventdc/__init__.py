"""eventdc: event-camera-guided depth completion in dynamic scenes."""

from eventdc.errors import EventDCError

__version__ = "0.1.0"
__all__ = ["EventDCError", "__version__"]
