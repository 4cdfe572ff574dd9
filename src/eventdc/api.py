"""The Python API: load a trained model, complete depth from arrays, read event files.

    import eventdc
    rgb = eventdc.read_rgb("frame.png")            # H x W x 3 uint8
    sparse = eventdc.read_depth("lidar.png")       # H x W metres, 0 = no point
    events = eventdc.read_events("rec.raw")        # any supported format
    model = eventdc.load("eventdc-tiny")           # shipped weights or a checkpoint path
    calib = eventdc.read_calib("calib.yaml")       # K and, optionally, the LiDAR's sweep
    depth = model.complete(rgb, sparse, events, K=calib["K"], sparse_time=eventdc.point_times(sparse, calib))

Nothing heavy is imported until a function here runs, so ``import eventdc`` stays fast.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np
    import torch

    from eventdc.events.stream import EventStream

class DepthCompleter:
    """A trained depth-completion model and what reading its inputs needs (event representation,
    event window). Made by :func:`load`; :meth:`complete` runs it on one sample."""

    def __init__(self, state: dict, device: str = "cpu", use_ema: bool = True):
        import torch

        from eventdc.checkpoint import model_from_checkpoint
        from eventdc.events.representations import make_representation
        from eventdc.runtime.batch import event_channels_of, event_window_of

        self.device = torch.device(device)
        self.model = model_from_checkpoint(state, use_ema=use_ema).to(self.device)
        self.name: str = state["model_spec"]["name"]
        self.source: str | None = state.get("path")
        self.representation = make_representation(**state["config"]["data"]["representation"])
        self.event_channels: int = event_channels_of(state)
        self.window_us: tuple[int, int] = event_window_of(state)

    def __repr__(self) -> str:
        return (f"DepthCompleter({self.name!r} from {self.source}, events: {self.representation.name} "
                f"with {self.event_channels} channels, window {self.window_us} us)")

    def complete(self, rgb: np.ndarray | torch.Tensor, sparse: np.ndarray | torch.Tensor,
                 events: EventStream | np.ndarray | torch.Tensor, *, timestamp_us: int | None = None,
                 K: np.ndarray | torch.Tensor | None = None,
                 sparse_time: np.ndarray | torch.Tensor | None = None) -> np.ndarray | torch.Tensor:
        """Dense depth in metres for one sample of any size (H x W).

        - ``rgb``: a numpy H x W x 3 array or a torch 3 x H x W tensor, uint8 (0-255) or float in [0, 1].
        - ``sparse``: H x W depth in metres (numpy or torch; 1 x H x W too), 0 = no measurement.
        - ``events``: an :class:`~eventdc.events.EventStream` on the same H x W sensor, turned into the
          model's representation (with ``timestamp_us``: only the events in the model's training window
          around that image time; without: every event of the stream), or an already represented
          C x H x W array/tensor with the model's channel count.
        - ``K``: 3 x 3 intrinsics, for models that use them (eventdc-tiny's guidance sees the viewing rays).
        - ``sparse_time``: H x W, each LiDAR point's capture instant in s relative to the image
          (negative: before it; ``eventdc.geometry.sweep_times`` for a rotating LiDAR), for a model
          that deskews the points (eventdc-tiny). Without it such a model takes every instant as 0
          and leaves the points where they were measured (with a warning).

        Returns a float32 H x W array if ``rgb`` is a numpy array, else a CPU torch tensor.
        The result equals ``eventdc infer``'s on the same inputs.
        """
        import torch

        from eventdc.runtime.batch import check_inputs, make_batch, predict
        from eventdc.runtime.device import to_device

        batch = make_batch(rgb, sparse, events, self.representation, K=K, sparse_time=sparse_time,
                           timestamp_us=timestamp_us, window_us=self.window_us)
        check_inputs(batch, self.event_channels)
        depth = predict(self.model, to_device(batch, self.device))[0, 0].cpu()
        return depth if torch.is_tensor(rgb) else depth.numpy()


def load(name_or_path: str | os.PathLike = "eventdc-tiny", *, device: str = "cpu",
         use_ema: bool = True) -> DepthCompleter:
    """A trained model: the name of shipped weights (``eventdc pretrained list``) or a checkpoint
    file written by ``eventdc train``. ``use_ema``: the EMA weights where the checkpoint has them."""
    from eventdc.checkpoint import load_checkpoint
    from eventdc.pretrained import resolve_checkpoint

    return DepthCompleter(load_checkpoint(resolve_checkpoint(name_or_path)), device=device, use_ema=use_ema)


def read_events(path: str | os.PathLike, format: str | None = None, **options: Any) -> EventStream:
    """A whole event file as one :class:`~eventdc.events.EventStream` (x, y, t in µs, p); the format
    is detected from the file (DSEC/MVSEC/Metavision/evlib HDF5, Prophesee RAW and DAT, AEDAT 4,
    text, ROS bags, npz) unless ``format`` names it. ``options`` go to the reader (e.g. width, height)."""
    from eventdc.events.formats import read_events as read

    return read(path, format, **options)


def read_calib(path: str | os.PathLike) -> dict:
    """A calib.yaml (docs/dataset-format.md): ``K`` as a 3 x 3 array, and the optional ``extrinsics``
    and ``lidar_sweep``, checked (a clear error naming the file otherwise)."""
    from pathlib import Path

    from eventdc.datasets.layout import read_calib as read

    return read(Path(path))


def point_times(sparse: np.ndarray, calib: dict) -> np.ndarray | None:
    """Each LiDAR point's capture instant (H x W s relative to the image, 0 where ``sparse`` is 0) from
    a :func:`read_calib` calibration's ``lidar_sweep``, for ``complete(sparse_time=...)``; None
    without a sweep (eventdc-tiny then leaves the points where they were measured)."""
    from eventdc.datasets.layout import point_times_of

    return point_times_of(sparse, calib)


def read_rgb(path: str | os.PathLike) -> np.ndarray:
    """An 8-bit PNG as an H x W x 3 uint8 RGB array."""
    from eventdc.io import read_rgb as read

    return read(path)


def read_depth(path: str | os.PathLike) -> np.ndarray:
    """A uint16 depth PNG (metres x 256, KITTI) as H x W float32 metres, 0 = no measurement."""
    from eventdc.io import read_depth as read

    return read(path)


def write_depth(path: str | os.PathLike, depth_m: np.ndarray) -> None:
    """Write H x W metres as a uint16 depth PNG (metres x 256, KITTI), atomically."""
    from eventdc.io import write_depth as write

    write(path, depth_m)
