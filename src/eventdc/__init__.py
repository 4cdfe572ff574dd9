"""eventdc: event-camera-guided depth completion in dynamic scenes.

The Python API (``eventdc.api``; nothing heavy is imported until it is used)::

    model = eventdc.load("eventdc-tiny")          # shipped weights or a checkpoint path
    depth = model.complete(rgb, sparse, events)   # numpy or torch in; metres out; any size
    events = eventdc.read_events("rec.raw")       # any supported format
"""

from eventdc.version import __version__
from eventdc.errors import EventDCError
from eventdc.api import (DepthCompleter, load, point_times, read_calib, read_depth, read_events,  # noqa: E402
                         read_rgb, write_depth)

__all__ = ["DepthCompleter", "EventDCError", "__version__", "load", "point_times", "read_calib", "read_depth",
           "read_events", "read_rgb", "write_depth"]
