"""The numba fast path of ``models.propagation.convex_propagate`` for inference: the steps in one kernel.

Why: in PyTorch eager every propagation step is 8 multiplies and 8 adds of whole full-resolution
planes plus a pad, so 12 steps at 320×256 stream ~200 planes through memory. Here a step is one pass
over the pixels that reads the 8 weights and the 3×3 neighbourhood of the previous estimate and
writes the new one (BENCHMARKS.md, "eventdc-tiny's latency", says what it saves).

The caller computes the weights (the softmax, the anchor folded in) with the very tensors the
pure-PyTorch path uses; the kernel runs its steps, ``h ← base + Σₖ w'ₖ·neighbourₖ(h)``, in the same
order of operations (neighbours row-major, centre skipped, the border pixel replicated), so the two
agree to the last bit unless the compiler contracts a multiply-add. No gradient: ``convex_propagate``
takes it only where none is needed.
"""

from __future__ import annotations

import numba
import numpy as np
import torch
from torch import Tensor


def supports(*tensors: Tensor) -> bool:
    """CPU float32/float64, all alike, and no gradient wanted through any of them."""
    first = tensors[0]
    return (first.device.type == "cpu" and first.dtype in (torch.float32, torch.float64)
            and all(t.device == first.device and t.dtype == first.dtype for t in tensors)
            and not (torch.is_grad_enabled() and any(t.requires_grad for t in tensors)))


@numba.njit(cache=True, nogil=True)
def _propagate_kernel(initial, base, weights, iterations, out):
    """initial, base (B, H, W), weights (B, 8, H, W) -> out (B, H, W)."""
    n, h, w = initial.shape
    current = np.empty((h + 2, w + 2), initial.dtype)  # replicate-padded by one pixel
    following = np.empty((h + 2, w + 2), initial.dtype)
    for b in range(n):
        for y in range(h):
            for x in range(w):
                current[y + 1, x + 1] = initial[b, y, x]
        _replicate_border(current)
        for _ in range(iterations):
            for y in range(h):
                # Contiguous rows, so that the loop over x vectorises.
                w0, w1, w2, w3 = weights[b, 0, y], weights[b, 1, y], weights[b, 2, y], weights[b, 3, y]
                w4, w5, w6, w7 = weights[b, 4, y], weights[b, 5, y], weights[b, 6, y], weights[b, 7, y]
                by, above, row, below, result = base[b, y], current[y], current[y + 1], current[y + 2], following[y + 1]
                for x in range(w):
                    acc = by[x]
                    acc += w0[x] * above[x]
                    acc += w1[x] * above[x + 1]
                    acc += w2[x] * above[x + 2]
                    acc += w3[x] * row[x]
                    acc += w4[x] * row[x + 2]
                    acc += w5[x] * below[x]
                    acc += w6[x] * below[x + 1]
                    acc += w7[x] * below[x + 2]
                    result[x + 1] = acc
            _replicate_border(following)
            current, following = following, current
        for y in range(h):
            for x in range(w):
                out[b, y, x] = current[y + 1, x + 1]


# Element loops, not slice assignments, here and above: an array assignment makes numba compile its
# shape-mismatch error message (string formatting), ~4 s of the kernel's ~7 s first compile.
@numba.njit(cache=True, nogil=True, inline="always")
def _replicate_border(padded):
    h, w = padded.shape
    for x in range(1, w - 1):
        padded[0, x] = padded[1, x]
        padded[h - 1, x] = padded[h - 2, x]
    for y in range(h):
        padded[y, 0] = padded[y, 1]
        padded[y, w - 1] = padded[y, w - 2]


def propagate(initial: Tensor, base: Tensor, neighbour_weights: Tensor, iterations: int) -> Tensor:
    """``iterations`` steps from ``initial`` (B×1×H×W) with ``base`` (B×1×H×W) and the neighbours'
    weights (B×8×H×W), as ``convex_propagate`` computes them."""
    b, _, h, w = initial.shape
    out = np.empty((b, h, w), initial.detach().numpy().dtype)
    _propagate_kernel(initial.detach().reshape(b, h, w).contiguous().numpy(),
                      base.detach().reshape(b, h, w).contiguous().numpy(),
                      neighbour_weights.detach().contiguous().numpy(), int(iterations), out)
    return torch.from_numpy(out).view(b, 1, h, w)
