"""Event streams: the stream type, readers/writers, representations, and the simulator."""

from eventdc.events.stream import EventStream, check_events, concatenate, ms_to_idx, undistortion_map
from eventdc.events.representations import (Representation, make_representation, normalize_nonzero,
                                            to_event_frame, to_polarity_counts, to_time_surface, to_voxel_grid)
from eventdc.events.simulator import PRESETS as SIMULATOR_PRESETS, EventSimulator, SimulatorConfig, simulator_config
from eventdc.events.formats import (DsecEventFile, DsecWriter, detect_format, iter_events, read_events,
                                    write_dsec_h5, write_events)
from eventdc.events.interpolate import interpolate_frames

__all__ = [
    "DsecEventFile", "DsecWriter", "EventSimulator", "EventStream", "Representation", "SIMULATOR_PRESETS",
    "SimulatorConfig", "check_events", "concatenate", "detect_format", "interpolate_frames", "iter_events",
    "make_representation", "ms_to_idx", "normalize_nonzero", "read_events", "simulator_config",
    "to_event_frame", "to_polarity_counts", "to_time_surface", "to_voxel_grid", "undistortion_map",
    "write_dsec_h5", "write_events",
]
