"""Augmentations that act on every modality of a raw sample together, keeping K consistent.

They operate before tensors are made, on the numpy images and the events, so events are cropped and
flipped with the pixels they belong to. The datasets turn the events into their representation
(an :class:`EventGrid`) on the full frame first, so that a data-dependent normalisation (the voxel
grid's) is the same in a training crop as in full-frame evaluation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eventdc.errors import EventDCError

_IMAGE_KEYS = ("rgb", "sparse", "gt", "motion", "sparse_time", "lidar_motion")


class EventGrid:
    """A C x H x W event representation carried through augmentation like an EventStream.

    Cropping and flipping it equals cropping and flipping the events, then representing them, for
    integer event coordinates, except for per-grid normalisation, whose statistics stay the frame's.
    """

    def __init__(self, tensor):
        self.tensor = tensor
        self.height, self.width = tensor.shape[-2:]

    def __len__(self) -> int:
        return int((self.tensor != 0).any(0).sum())

    def crop(self, x0: int, y0: int, width: int, height: int) -> "EventGrid":
        return EventGrid(self.tensor[:, y0:y0 + height, x0:x0 + width].contiguous())

    def flip_x(self) -> "EventGrid":
        return EventGrid(self.tensor.flip(-1))


def represent_events(sample: dict, representation) -> dict:
    """The raw sample with its event stream replaced by ``representation``'s full-frame grid."""
    events = sample["events"]
    if isinstance(events, EventGrid) or not hasattr(events, "t"):
        return sample  # already represented, or an image-like form with its own converter
    H, W = sample["gt"].shape
    grid = representation(events, H, W, window=sample.get("event_window_us"))
    return dict(sample, events=EventGrid(grid))


def crop_sample(sample: dict, x0: int, y0: int, width: int, height: int) -> dict:
    H, W = sample["gt"].shape
    if x0 < 0 or y0 < 0 or x0 + width > W or y0 + height > H:
        raise EventDCError(f"crop {width}x{height}+{x0}+{y0} exceeds the {W}x{H} sample")
    out = dict(sample)
    for k in _IMAGE_KEYS:
        if out.get(k) is not None:
            out[k] = out[k][y0:y0 + height, x0:x0 + width]
    out["events"] = sample["events"].crop(x0, y0, width, height)
    K = sample["K"].copy()
    K[0, 2] -= x0
    K[1, 2] -= y0
    out["K"] = K
    return out


def hflip_sample(sample: dict) -> dict:
    W = sample["gt"].shape[1]
    out = dict(sample)
    for k in _IMAGE_KEYS:
        if out.get(k) is not None:
            out[k] = np.ascontiguousarray(out[k][:, ::-1])
    if out.get("lidar_motion") is not None:  # a motion to the right is one to the left in the mirror
        out["lidar_motion"] = out["lidar_motion"] * np.array([-1.0, 1.0], np.float32)
    out["events"] = sample["events"].flip_x()
    K = sample["K"].copy()
    K[0, 2] = (W - 1) - K[0, 2]  # pixel centres: x -> W-1-x
    out["K"] = K
    return out


def color_jitter(rgb: np.ndarray, rng: np.random.Generator, brightness: float, contrast: float,
                 saturation: float) -> np.ndarray:
    img = rgb.astype(np.float32)
    img *= rng.uniform(1 - brightness, 1 + brightness)
    mean = img.mean()
    img = (img - mean) * rng.uniform(1 - contrast, 1 + contrast) + mean
    grey = img.mean(axis=2, keepdims=True)
    img = (img - grey) * rng.uniform(1 - saturation, 1 + saturation) + grey
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


@dataclass
class Augment:
    """Random crop (to ``crop_size`` = (height, width)), horizontal flip and colour jitter."""

    crop_size: tuple[int, int] | None = None
    hflip: bool = True
    brightness: float = 0.2
    contrast: float = 0.2
    saturation: float = 0.2

    def __call__(self, sample: dict, rng: np.random.Generator) -> dict:
        if self.crop_size is not None:
            H, W = sample["gt"].shape
            ch, cw = self.crop_size
            if ch > H or cw > W:
                raise EventDCError(f"crop size {cw}x{ch} is larger than the {W}x{H} sample")
            sample = crop_sample(sample, int(rng.integers(0, W - cw + 1)), int(rng.integers(0, H - ch + 1)), cw, ch)
        if self.hflip and rng.random() < 0.5:
            sample = hflip_sample(sample)
        if self.brightness or self.contrast or self.saturation:
            sample = dict(sample, rgb=color_jitter(sample["rgb"], rng, self.brightness, self.contrast,
                                                   self.saturation))
        return sample
