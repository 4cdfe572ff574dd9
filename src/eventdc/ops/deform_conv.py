"""Deformable convolution (DCNv1/v2) with torchvision's signature and semantics.

Three kernels compute the same function; the backend picks one per call:
- ``"numba"`` (the default): fused numba CPU kernels (``deform_conv_numba.py``) for CPU
  float32/float64 tensors with conv groups == 1 (any offset groups), compiled on first use and
  cached on disk. Exact to the pure-PyTorch path (forward and every gradient, 1e-5, tested), and
  the fastest CPU path (BENCHMARKS.md). Everywhere else (other devices or dtypes, groups > 1, while
  tracing for ONNX or ``torch.compile``, or numba not importable) it takes the pure-PyTorch paths.
- ``"torch"``, pure PyTorch: on CPU (groups == 1, >= 16 channels per offset group) a tiled im2col
  through ``embedding_bag`` with a hand-written backward (``deform_conv_tiled.py``); everywhere
  else one ``grid_sample`` for all taps into an im2col buffer and one matmul, differentiated by
  autograd. ``grid_sample`` exports to ONNX (opset >= 16), so exported models run in ONNX Runtime;
  ``eventdc.runtime.onnx.model_to_onnx`` at opset >= 19 writes ONNX's ``DeformConv`` operator instead
  (``deform_conv_onnx.py``).
- ``"torchvision"`` calls ``torchvision.ops.deform_conv2d``.
All use torchvision's bilinear rule: corners outside the image contribute zero. The process-wide
default is set with :func:`set_default_backend` (or per call / per module, or a run's
``dcn_backend``).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from eventdc.errors import EventDCError
from eventdc.ops.deform_conv_onnx import OPERATOR, exporting_operator
from eventdc.ops.deform_conv_tiled import TiledDeformConv2d, supports
from eventdc.ops.dispatch import numba_module, tracing

BACKENDS = ("torch", "numba", "torchvision")
DEFAULT_BACKEND = "numba"  # the process-wide default until set_default_backend changes it
_default_backend = DEFAULT_BACKEND


def set_default_backend(name: str) -> None:
    """Choose the kernel used when a call or module does not name one."""
    global _default_backend
    if name not in BACKENDS:
        raise EventDCError(f"unknown deformable-conv backend {name!r} (choose from {', '.join(BACKENDS)})")
    _default_backend = name


def get_default_backend() -> str:
    return _default_backend


def _pair(v: int | tuple[int, int]) -> tuple[int, int]:
    return (v, v) if isinstance(v, int) else (int(v[0]), int(v[1]))


def _check_shapes(x: Tensor, offset: Tensor, weight: Tensor, mask: Tensor | None,
                  out_hw: tuple[int, int], taps: int) -> tuple[int, int]:
    n, c_in = x.shape[:2]
    c_out, c_per_group = weight.shape[:2]
    if c_in % c_per_group:
        raise EventDCError(f"input has {c_in} channels, not a multiple of the weight's {c_per_group}")
    groups = c_in // c_per_group
    if c_out % groups:
        raise EventDCError(f"{c_out} output channels do not split into {groups} groups")
    if offset.shape[1] % (2 * taps) or offset.shape[1] == 0:
        raise EventDCError(f"offset has {offset.shape[1]} channels; expected a multiple of 2*{taps}")
    offset_groups = offset.shape[1] // (2 * taps)
    if c_in % offset_groups:
        raise EventDCError(f"{c_in} input channels do not split into {offset_groups} offset groups")
    if tuple(offset.shape[2:]) != out_hw or offset.shape[0] != n:
        raise EventDCError(f"offset shape {tuple(offset.shape)} does not match the output "
                           f"{(n, 2 * taps * offset_groups, *out_hw)}")
    if mask is not None and (tuple(mask.shape) != (n, taps * offset_groups, *out_hw)):
        raise EventDCError(f"mask shape {tuple(mask.shape)}, expected {(n, taps * offset_groups, *out_hw)}")
    return groups, offset_groups


def _base_grid(out_hw: tuple[int, int], kernel: tuple[int, int], stride: tuple[int, int],
               padding: tuple[int, int], dilation: tuple[int, int], device, dtype) -> tuple[Tensor, Tensor]:
    """Undeformed sampling rows/columns: (K, Ho, 1) and (K, 1, Wo) for tap k = i*kw + j."""
    ho, wo = out_hw
    kh, kw = kernel
    ky = torch.arange(kh, device=device, dtype=dtype).repeat_interleave(kw) * dilation[0]
    kx = torch.arange(kw, device=device, dtype=dtype).repeat(kh) * dilation[1]
    oy = torch.arange(ho, device=device, dtype=dtype) * stride[0] - padding[0]
    ox = torch.arange(wo, device=device, dtype=dtype) * stride[1] - padding[1]
    return ky[:, None, None] + oy[None, :, None], kx[:, None, None] + ox[None, None, :]


def deform_conv2d(input: Tensor, offset: Tensor, weight: Tensor, bias: Tensor | None = None,
                  stride: int | tuple[int, int] = 1, padding: int | tuple[int, int] = 0,
                  dilation: int | tuple[int, int] = 1, mask: Tensor | None = None,
                  backend: str | None = None) -> Tensor:
    """Deformable convolution, as ``torchvision.ops.deform_conv2d``.

    Shapes: input N×C×H×W, weight C_out×(C/groups)×kh×kw, offset N×(2·G·kh·kw)×Ho×Wo with (dy, dx)
    pairs per tap (row-major taps) per offset group G, mask N×(G·kh·kw)×Ho×Wo (DCNv2; None = v1).
    """
    backend = backend or _default_backend
    stride, padding, dilation = _pair(stride), _pair(padding), _pair(dilation)
    if backend == "torchvision":
        import torchvision.ops

        return torchvision.ops.deform_conv2d(input, offset, weight, bias, stride=stride, padding=padding,
                                             dilation=dilation, mask=mask)
    if backend not in BACKENDS:
        raise EventDCError(f"unknown deformable-conv backend {backend!r} (choose from {', '.join(BACKENDS)})")

    n, c_in, h, w = input.shape
    c_out, _, kh, kw = weight.shape
    taps = kh * kw
    ho = (h + 2 * padding[0] - dilation[0] * (kh - 1) - 1) // stride[0] + 1
    wo = (w + 2 * padding[1] - dilation[1] * (kw - 1) - 1) // stride[1] + 1
    if ho <= 0 or wo <= 0:
        raise EventDCError(f"input {h}x{w} is too small for kernel {kh}x{kw} with this padding/dilation")
    groups, offset_groups = _check_shapes(input, offset, weight, mask, (ho, wo), taps)
    if backend == "numba" and input.device.type == "cpu" and not tracing():
        kernels = numba_kernels()
        if kernels and kernels.supports(input, groups, offset, mask, weight, bias):
            return kernels.NumbaDeformConv2d.apply(input, offset, mask, weight, bias, stride, padding, dilation)
    if exporting_operator():  # one node that exports as ONNX's DeformConv
        return _deform_conv2d_operator(input, offset, weight, bias, mask, list(stride), list(padding),
                                       list(dilation), groups, offset_groups)
    if groups == 1 and input.device.type == "cpu" and supports(input, offset_groups) and not tracing():
        out = TiledDeformConv2d.apply(input, offset, mask, weight, stride, padding, dilation)
        return out if bias is None else out.add_(bias.view(1, c_out, 1, 1))  # in place: no second output
    return _reference_deform_conv2d(input, offset, weight, bias, stride, padding, dilation, mask,
                                    (ho, wo), groups, offset_groups)


def numba_kernels():
    """The numba kernels' module, or None where numba cannot be imported (then the "numba" backend runs
    the pure-PyTorch paths)."""
    return numba_module("deform_conv_numba")


def _reference_deform_conv2d(input, offset, weight, bias, stride, padding, dilation, mask, out_hw,
                             groups, offset_groups) -> Tensor:
    """One ``grid_sample`` for all taps, then one matmul: any device, any groups, ONNX-exportable."""
    n, c_in, h, w = input.shape
    c_out, _, kh, kw = weight.shape
    taps = kh * kw
    ho, wo = out_hw
    # Sampling positions in pixels, per offset group and tap: (N, G, K, Ho, Wo).
    offset = offset.view(n, offset_groups, taps, 2, ho, wo)
    base_y, base_x = _base_grid((ho, wo), (kh, kw), stride, padding, dilation, input.device, offset.dtype)
    y = base_y + offset[:, :, :, 0]
    x = base_x + offset[:, :, :, 1]
    # grid_sample with align_corners=False maps pixel p to (2p + 1)/size - 1; with zeros padding its
    # bilinear rule (out-of-image corners contribute 0) is torchvision's.
    grid = torch.stack(((2 * x + 1) / w - 1, (2 * y + 1) / h - 1), dim=-1)
    grid = grid.view(n * offset_groups, taps * ho, wo, 2)
    sampled = F.grid_sample(input.reshape(n * offset_groups, c_in // offset_groups, h, w), grid,
                            mode="bilinear", padding_mode="zeros", align_corners=False)
    # (N·G, C/G, K·Ho, Wo) -> (N, G, C/G, K, Ho·Wo): channel-major, tap-minor, as the weights flatten.
    columns = sampled.view(n, offset_groups, c_in // offset_groups, taps, ho * wo)
    if mask is not None:
        columns = columns * mask.view(n, offset_groups, 1, taps, ho * wo)
    columns = columns.reshape(n, groups, (c_in // groups) * taps, ho * wo)
    out = torch.matmul(weight.reshape(groups, c_out // groups, -1), columns)  # (N, groups, Cout/g, L)
    out = out.reshape(n, c_out, ho, wo)
    if bias is not None:
        out = out + bias.view(1, c_out, 1, 1)
    return out


@torch.library.custom_op(OPERATOR, mutates_args=())
def _deform_conv2d_operator(input: Tensor, offset: Tensor, weight: Tensor, bias: Tensor | None, mask: Tensor | None,
                            stride: list[int], padding: list[int], dilation: list[int], groups: int,
                            offset_groups: int) -> Tensor:
    """What the ONNX exporter traces as one node (deform_conv_onnx.py); it runs the grid_sample path."""
    out_hw = tuple(offset.shape[-2:])
    return _reference_deform_conv2d(input, offset, weight, bias, tuple(stride), tuple(padding), tuple(dilation),
                                    mask, out_hw, groups, offset_groups)


@_deform_conv2d_operator.register_fake
def _(input, offset, weight, bias, mask, stride, padding, dilation, groups, offset_groups):
    return input.new_empty((input.shape[0], weight.shape[0], *offset.shape[-2:]))


class DeformConv2d(nn.Module):
    """DCNv2 layer whose offsets (and optionally mask) are predicted from a guidance feature.

    ``forward(x, guide=None)``: a ``guide_channels``-channel conv on ``guide`` (``x`` when None)
    predicts 2K offsets per offset group, plus K mask logits when ``learn_mask`` (mask = 2·sigmoid,
    so 1 at initialisation; a fixed mask of 1 otherwise). The predictor is zero-initialised, so at
    initialisation the layer is exactly the plain convolution with ``weight``.
    """

    def __init__(self, in_channels: int, out_channels: int, kernel_size: int = 3, stride: int = 1,
                 padding: int | None = None, dilation: int = 1, groups: int = 1, bias: bool = True,
                 offset_groups: int = 1, learn_mask: bool = True, guide_channels: int | None = None,
                 backend: str | None = None):
        super().__init__()
        if in_channels % groups or out_channels % groups or in_channels % offset_groups:
            raise EventDCError(f"channels {in_channels}->{out_channels} do not split into "
                               f"{groups} groups / {offset_groups} offset groups")
        if backend is not None and backend not in BACKENDS:
            raise EventDCError(f"unknown deformable-conv backend {backend!r} (choose from {', '.join(BACKENDS)})")
        self.kernel_size = _pair(kernel_size)
        self.stride, self.dilation = _pair(stride), _pair(dilation)
        self.padding = _pair(dilation * (kernel_size - 1) // 2 if padding is None else padding)
        self.learn_mask, self.backend, self.offset_groups = learn_mask, backend, offset_groups
        taps = self.kernel_size[0] * self.kernel_size[1]
        self.weight = nn.Parameter(torch.empty(out_channels, in_channels // groups, *self.kernel_size))
        self.bias = nn.Parameter(torch.zeros(out_channels)) if bias else None
        nn.init.kaiming_uniform_(self.weight, a=math.sqrt(5))
        self.offset_predictor = nn.Conv2d(guide_channels or in_channels,
                                          offset_groups * taps * (3 if learn_mask else 2),
                                          self.kernel_size, self.stride, self.padding, self.dilation)
        nn.init.zeros_(self.offset_predictor.weight)
        nn.init.zeros_(self.offset_predictor.bias)

    def forward(self, x: Tensor, guide: Tensor | None = None) -> Tensor:
        pred = self.offset_predictor(x if guide is None else guide)
        taps = self.kernel_size[0] * self.kernel_size[1]
        n_offsets = 2 * taps * self.offset_groups
        offset = pred[:, :n_offsets]
        mask = 2 * torch.sigmoid(pred[:, n_offsets:]) if self.learn_mask else None
        return deform_conv2d(x, offset, self.weight, self.bias, self.stride, self.padding, self.dilation,
                             mask, backend=self.backend)
