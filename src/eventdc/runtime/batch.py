"""Model inputs: batches from dataset samples or arrays, their checks, and padded prediction.

EventDC needs H and W to be multiples of 32. ``predict`` pads the inputs at the bottom and right
(RGB by edge replication; sparse depth and events with zeros, i.e. "no measurement", "no events"),
runs the model and crops the prediction back, so K and every pixel keep their meaning.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from eventdc.errors import EventDCError

DEFAULT_WINDOW_US = (-15000, 15000)  # the event window of checkpoints that record none (+-15 ms)

# The image-shaped inputs of a batch, and how each is padded (``sparse_time``: each LiDAR point's
# capture instant, which eventdc-tiny's deskew reads; ``lidar_motion``: a training target).
_PAD_MODE = {"rgb": "replicate", "sparse": "constant", "events": "constant", "sparse_time": "constant",
             "lidar_motion": "constant"}


def padded_size(height: int, width: int, multiple: int = 32) -> tuple[int, int]:
    return -(-height // multiple) * multiple, -(-width // multiple) * multiple


def pad_inputs(batch: dict, multiple: int = 32) -> dict:
    """A copy of ``batch`` whose image inputs are padded (bottom, right) to a multiple of ``multiple``."""
    H, W = batch["rgb"].shape[-2:]
    Hp, Wp = padded_size(H, W, multiple)
    if (Hp, Wp) == (H, W):
        return batch
    out = dict(batch)
    for key, mode in _PAD_MODE.items():
        if key in batch:
            out[key] = F.pad(batch[key], (0, Wp - W, 0, Hp - H), mode=mode)
    return out


def check_inputs(batch: dict, event_channels: int | None = None, source=None) -> None:
    """Sizes agree between modalities, and the event channels match what the model was trained on."""
    H, W = batch["rgb"].shape[-2:]
    for key in ("sparse", "events", "gt", "sparse_time"):
        if key in batch and tuple(batch[key].shape[-2:]) != (H, W):
            h, w = batch[key].shape[-2:]
            raise EventDCError(f"{key} is {w}x{h} but rgb is {W}x{H}", source)
    if event_channels is not None and "events" in batch and batch["events"].shape[-3] != event_channels:
        raise EventDCError(f"events have {batch['events'].shape[-3]} channels but the model was trained "
                           f"with {event_channels} (representation mismatch)", source)


@torch.no_grad()
def predict(model: nn.Module, batch: dict, multiple: int | None = None) -> torch.Tensor:
    """``pred`` (B×1×H×W, m) at the input's own size, for a batch of any H, W."""
    multiple = multiple or int(getattr(model, "size_multiple", 32))
    H, W = batch["rgb"].shape[-2:]
    try:
        out = model(pad_inputs(batch, multiple))
    except KeyError as exc:
        raise EventDCError(f"the model needs input {exc} (for K, pass --calib)") from None
    return out["pred"][..., :H, :W].float()


def event_channels_of(state: dict) -> int:
    """The event channels the checkpoint's model was trained on."""
    from eventdc.events.representations import make_representation

    if state.get("event_channels"):
        return int(state["event_channels"])
    return make_representation(**state["config"]["data"]["representation"]).channels


def as_batch(sample: dict) -> dict:
    """A dataset sample (C×H×W tensors) as a batch of one."""
    return {k: (v[None] if torch.is_tensor(v) else v) for k, v in sample.items()}



def rgb_tensor(rgb, source=None) -> torch.Tensor:
    """3 x H x W float32 in [0, 1] from a numpy H x W x 3 or a torch 3 x H x W image, uint8 (0-255,
    divided by 255 as the datasets do) or float in [0, 1]."""
    if torch.is_tensor(rgb):
        t = rgb.detach().cpu()
        t = t[0] if t.ndim == 4 and t.shape[0] == 1 else t
        if t.ndim != 3 or t.shape[0] != 3:
            raise EventDCError(f"an rgb tensor must be 3 x H x W, got shape {tuple(rgb.shape)}", source)
    else:
        a = np.asarray(rgb)
        if a.ndim != 3 or a.shape[2] != 3:
            raise EventDCError(f"an rgb array must be H x W x 3, got shape {a.shape}", source)
        t = torch.from_numpy(np.ascontiguousarray(a.transpose(2, 0, 1)))
    if t.dtype == torch.uint8:
        return t.float() / 255.0
    t = t.float()
    if not torch.isfinite(t).all() or t.min() < 0 or t.max() > 1:
        raise EventDCError("a float rgb image must hold values in [0, 1] (uint8 images: 0-255)", source)
    return t


def plane_tensor(value, name: str, channels: bool = False, source=None) -> torch.Tensor:
    """1 x H x W (or C x H x W with ``channels``) float32 from numpy or torch; H x W is one channel."""
    t = value.detach().cpu() if torch.is_tensor(value) else torch.from_numpy(np.asarray(value))
    t = t[0] if t.ndim == 4 and t.shape[0] == 1 else t
    t = t[None] if t.ndim == 2 and not channels else t
    if t.ndim != 3 or (not channels and t.shape[0] != 1):
        raise EventDCError(f"{name} must be {'C x H x W' if channels else 'H x W'}, got shape "
                           f"{tuple(value.shape)}", source)
    return t.float().contiguous()


def events_tensor(stream, representation, height: int, width: int, timestamp_us: int | None,
                  window_us: tuple[int, int], source=None) -> torch.Tensor:
    """``representation`` of ``stream`` on the H x W grid: the events in ``window_us`` (relative, µs)
    around ``timestamp_us``, or every event when it is None (as the datasets' ``to_tensors`` does)."""
    if (stream.width, stream.height) != (width, height):
        raise EventDCError(f"events are {stream.width}x{stream.height} but the RGB image is {width}x{height}",
                           source)
    window = None
    if timestamp_us is not None:
        window = (int(timestamp_us) + int(window_us[0]), int(timestamp_us) + int(window_us[1]))
        stream = stream.slice_time(*window)
    if len(stream) == 0:
        raise EventDCError("no events in the window" + ("" if window is None else
                           f" [{window[0]}, {window[1]}) us"), source)
    return representation(stream, height, width, window=window)


def make_batch(rgb, sparse, events, representation, *, K=None, sparse_time=None, timestamp_us: int | None = None,
               window_us: tuple[int, int] = DEFAULT_WINDOW_US, sources: dict | None = None) -> dict:
    """A batch of one from arrays (numpy or torch): ``rgb`` (:func:`rgb_tensor`), ``sparse`` H x W
    metres, ``events`` an EventStream (:func:`events_tensor`) or an already represented C x H x W
    array, ``K`` 3 x 3 or None, ``sparse_time`` H x W s (each point's capture instant relative to the
    image) or None. ``sources`` names the file of each input in errors."""
    from eventdc.events.stream import EventStream

    src = sources or {}
    image = rgb_tensor(rgb, src.get("rgb"))
    H, W = image.shape[-2:]
    depth = plane_tensor(sparse, "sparse depth", source=src.get("sparse"))
    if tuple(depth.shape[-2:]) != (H, W):
        raise EventDCError(f"sparse depth is {depth.shape[-1]}x{depth.shape[-2]} but the RGB image is {W}x{H}",
                           src.get("sparse"))
    if not torch.isfinite(depth).all() or (depth < 0).any():
        raise EventDCError("sparse depth must be finite metres >= 0 (0 = no measurement)", src.get("sparse"))
    if isinstance(events, EventStream):
        grid = events_tensor(events, representation, H, W, timestamp_us, window_us, src.get("events"))
    elif timestamp_us is not None:
        raise EventDCError("timestamp_us selects events from an EventStream, not from a represented array")
    else:
        grid = plane_tensor(events, "events", channels=True, source=src.get("events"))
    batch = {"rgb": image[None], "sparse": depth[None], "events": grid[None]}
    if sparse_time is not None:
        times = plane_tensor(sparse_time, "sparse_time", source=src.get("sparse_time"))
        if tuple(times.shape[-2:]) != (H, W):
            raise EventDCError(f"sparse_time is {times.shape[-1]}x{times.shape[-2]} but the RGB image is {W}x{H}",
                               src.get("sparse_time"))
        if not torch.isfinite(times).all():
            raise EventDCError("sparse_time must be finite seconds", src.get("sparse_time"))
        batch["sparse_time"] = times[None] * (depth[None] > 0)  # an instant only where there is a point
    if K is not None:  # no made-up intrinsics: a model that needs K asks for them
        K = torch.as_tensor(np.asarray(K, dtype=np.float32))
        if K.shape != (3, 3):
            raise EventDCError(f"K must be a 3x3 matrix, got shape {tuple(K.shape)}", src.get("K"))
        batch["K"] = K[None]
    check_inputs(batch, source=src.get("events"))
    return batch


def needs_point_times(state: dict) -> bool:
    """Whether the checkpoint's model reads ``sparse_time`` (its training data had ``point_times``)."""
    return bool((state["config"]["data"].get("options") or {}).get("point_times"))


def event_window_of(state: dict) -> tuple[int, int]:
    """The event window (µs around each image) the checkpoint's training data used."""
    return tuple(state.get("event_window_us") or DEFAULT_WINDOW_US)


def synthetic_batch(width: int, height: int, event_channels: int = 5, batch: int = 1, seed: int = 0) -> dict:
    """Inputs of the model contract with plausible statistics (values do not affect timing much)."""
    g = torch.Generator().manual_seed(seed)
    sparse = torch.rand(batch, 1, height, width, generator=g) * 50 + 2
    sparse *= torch.rand(batch, 1, height, width, generator=g) < 0.05
    events = torch.randn(batch, event_channels, height, width, generator=g)
    events *= torch.rand(batch, 1, height, width, generator=g) < 0.1
    K = torch.tensor([[width, 0, (width - 1) / 2], [0, width, (height - 1) / 2], [0, 0, 1]],
                     dtype=torch.float32).expand(batch, 3, 3).contiguous()
    rgb = torch.rand(batch, 3, height, width, generator=g)
    # A 10 Hz sweep: each point captured 0-100 ms before the image.
    sparse_time = -0.1 * torch.rand(batch, 1, height, width, generator=g) * (sparse > 0)
    return {"rgb": rgb, "sparse": sparse, "events": events, "K": K, "sparse_time": sparse_time}
