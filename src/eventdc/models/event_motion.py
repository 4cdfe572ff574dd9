"""Motion cues from the events for the residual head's guidance (ours, design rounds 16 and 17): a
correlation feature and each pixel's mean event time.

Why: the deskew needs each moving object's image velocity, and the events are the one input that carries
it, but the head's convolutions recovered only ~0.4 of it (BENCHMARKS.md, "Rounds 14 to 17: the deskew
probe"). A convolution adds its inputs; matching where an edge is early in the window with where it is late
needs their product, which is what a correlation volume computes (RAFT's cost volume, here between the
first and the last time bins of one voxel grid instead of between two frames).

A 1×1 projection of the volume, ``Σ_d W_c(d) · early(x) · late(x + d)``, equals ``early(x) · (W_c ⋆ late)(x)``:
one (2r+1)² conv of the late map, times the early map. That is the same function as building the (2r+1)²
channels and projecting them, without that (2r+1)²-channel tensor (tests/test_event_motion.py checks the two
agree).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

# Each pixel's mean event time over its bins' |events| weights; a pixel without events gets 0 (the window's
# middle), and this keeps the division finite there.
TIME_EPS = 1e-3


def event_time_planes(events: Tensor) -> Tensor:
    """Voxel grid (B×C×H×W, C >= 2 time bins spanning the window) -> B×2×H×W: each pixel's mean event time
    (the bins weighted by |events|, -1 at the window's start, +1 at its end, 0 without events) and
    log(1 + Σ |events|). A slow edge crosses the pixels it passes at different times, so the spatial slope
    of the mean time is its inverse speed, which a conv reads off the plane; from the bins themselves the
    same needs a division that no conv computes (design round 17)."""
    weights = events.abs()
    total = weights.sum(1, keepdim=True)
    bins = events.shape[1]
    # A constant, not torch.linspace: with linspace the exported guide Conv found no ONNX Runtime kernel (test_export).
    times = torch.tensor([2.0 * b / (bins - 1) - 1.0 for b in range(bins)], dtype=events.dtype,
                         device=events.device).view(1, -1, 1, 1)
    return torch.cat(((weights * times).sum(1, keepdim=True) / (total + TIME_EPS), torch.log1p(total)), 1)


# Each map is divided by its local RMS (3×3 cells) plus this, so that the feature does not grow with the
# scene's contrast; a lone event in an empty 3×3 (0.25 after the 2×2 average, RMS 0.08) stays about as
# strong as a dense edge (about 1, RMS about 0.6).
CONTRAST_EPS = 0.1


def early_late(events: Tensor) -> tuple[Tensor, Tensor]:
    """Voxel grid (B×C×H×W, C >= 3 time bins) -> the early and the late half of its bins' events, each
    summed, averaged over 2×2 pixels and contrast-normalised: two B×1×H/2×W/2 maps."""
    half = events.shape[1] // 2
    maps = []
    for part in (events[:, :half], events[:, -half:]):
        x = F.avg_pool2d(part.sum(1, keepdim=True), 2)
        maps.append(x / (F.avg_pool2d(x * x, 3, 1, 1).sqrt() + CONTRAST_EPS))
    return maps[0], maps[1]


class EventCorrelation(nn.Module):
    """Events (B×C×H×W) -> B×g×H/2×W/2: ``g`` learned projections of the correlation of the early half of
    the time bins with the late half shifted by up to ``radius`` cells (H/2) each way."""

    def __init__(self, radius: int, channels: int):
        super().__init__()
        self.radius = int(radius)
        size = 2 * self.radius + 1
        self.late_filter = nn.Conv2d(1, channels, size, padding=self.radius, bias=False)  # W_c(d), d in [-r, r]²
        self.bias = nn.Parameter(torch.zeros(1, channels, 1, 1))

    def forward(self, events: Tensor) -> Tensor:
        early, late = early_late(events)
        return early * self.late_filter(late) + self.bias
