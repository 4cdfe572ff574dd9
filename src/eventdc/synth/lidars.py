"""The LiDAR models the engine simulates: beam elevation tables and columns per turn (data only, so
that the config can check a model's name without importing the sensors)."""

from __future__ import annotations

import numpy as np


def _hdl64e() -> np.ndarray:
    # Upper block: +2 to -8.33 deg in 1/3 deg steps; lower block: -8.83 to -24.33 in 1/2 deg steps.
    return np.concatenate([np.linspace(2.0, -8.33, 32), np.linspace(-8.83, -24.33, 32)])


# Elevation tables in degrees, top beam first.
LIDAR_MODELS: dict[str, np.ndarray] = {
    "os1-128": np.linspace(22.5, -22.5, 128),
    "hdl-64e": _hdl64e(),
    "vlp-16": np.linspace(15.0, -15.0, 16),
}
LIDAR_COLUMNS = {"os1-128": 1024, "hdl-64e": 2048, "vlp-16": 1800}
