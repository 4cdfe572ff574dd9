"""Radial (zoom) motion blur, the paper's SemiSyn blur (docs/synth.md).

A camera moving forward sees the scene expand about the focus of expansion during the exposure.
Averaging copies of the frame magnified about that point approximates the integrated exposure.
"""

from __future__ import annotations

import cv2
import numpy as np

from eventdc.errors import EventDCError


def radial_blur(image: np.ndarray, strength: float, steps: int,
                center: tuple[float, float] | None = None) -> np.ndarray:
    """Mean of ``steps`` copies of ``image`` scaled about ``center`` by factors in [1, 1 + strength].

    ``image``: H x W or H x W x C float32, linear intensity (blur is an exposure integral, so it
    must be applied before any gamma). ``center``: (x, y) in pixels, default the image centre
    ((W-1)/2, (H-1)/2). Returns the same shape and dtype float32. ``strength`` 0 or ``steps`` 1
    returns the input unchanged.
    """
    image = np.asarray(image)
    if image.ndim not in (2, 3) or image.shape[0] == 0 or image.shape[1] == 0:
        raise EventDCError(f"radial_blur needs an H x W or H x W x C image, got shape {image.shape}")
    if not np.isfinite(strength) or strength < 0:
        raise EventDCError(f"radial_blur strength must be a finite number >= 0, got {strength}")
    if int(steps) != steps or steps < 1:
        raise EventDCError(f"radial_blur steps must be an integer >= 1, got {steps}")
    image = image.astype(np.float32, copy=False)
    if strength == 0 or steps == 1:
        return image.copy()
    h, w = image.shape[:2]
    cx, cy = ((w - 1) / 2.0, (h - 1) / 2.0) if center is None else (float(center[0]), float(center[1]))
    xs = np.arange(w, dtype=np.float64) - cx
    ys = np.arange(h, dtype=np.float64) - cy
    acc = np.zeros(image.shape, np.float64)
    # OpenCV's remap handles at most 4 channels; split wider images.
    chans = [image] if image.ndim == 2 or image.shape[2] <= 4 else [image[..., c] for c in range(image.shape[2])]
    for s in np.linspace(1.0, 1.0 + strength, int(steps)):
        # A copy magnified by s shows at pixel p what the original shows at center + (p - center) / s.
        map_x = np.broadcast_to((cx + xs / s)[None, :], (h, w)).astype(np.float32)
        map_y = np.broadcast_to((cy + ys / s)[:, None], (h, w)).astype(np.float32)
        warped = [cv2.remap(c, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE) for c in chans]
        out = warped[0] if len(warped) == 1 else np.stack(warped, axis=-1)
        acc += out.reshape(image.shape)
    return (acc / steps).astype(np.float32)
