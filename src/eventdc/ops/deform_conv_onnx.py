"""Deformable convs exported as ONNX's own ``DeformConv`` operator (opset >= 19).

Why: traced through the pure-PyTorch path, a DCN becomes a ``GridSample`` of every tap plus a
``MatMul`` in the ONNX graph; ONNX Runtime's CPU ``DeformConv`` kernel computes the same faster
(eventdc-tiny: BENCHMARKS.md, "eventdc-tiny's latency"). ``eventdc.runtime.onnx.model_to_onnx`` turns
this on for opset 19 and newer (:func:`deform_conv_operator`); a plain ``torch.onnx.export`` keeps the
``GridSample`` form, which any opset >= 16 runs. The operator follows torchvision's convention
(offsets as (dy, dx) per tap, zero outside the image), as ``deform_conv2d`` does: parity is tested.
"""

from __future__ import annotations

import threading
from contextlib import contextmanager

import torch

DEFORM_CONV_OPSET = 19  # DeformConv's first opset
OPERATOR = "eventdc::deform_conv2d"  # the custom op deform_conv2d calls while exporting_operator()
_state = threading.local()
_registered = False


def exporting_operator() -> bool:
    """Whether the current ONNX export writes DCNs as ``DeformConv``."""
    return getattr(_state, "enabled", False) and torch.onnx.is_in_onnx_export()


@contextmanager
def deform_conv_operator(opset: int):
    """Around ``torch.onnx.export(..., opset_version=opset)``: DCNs export as ``DeformConv`` when
    ``opset >= 19``, else (and outside this block) as ``GridSample`` + ``MatMul``."""
    previous = getattr(_state, "enabled", False)
    _state.enabled = opset >= DEFORM_CONV_OPSET
    if _state.enabled:
        _register()
    try:
        yield
    finally:
        _state.enabled = previous


def _register() -> None:
    global _registered
    if _registered:
        return
    from torch.onnx import register_custom_op_symbolic
    from torch.onnx.symbolic_helper import _is_none, parse_args

    @parse_args("v", "v", "v", "v", "v", "is", "is", "is", "i", "i")
    def symbolic(g, input, offset, weight, bias, mask, stride, padding, dilation, groups, offset_groups):
        c_out, _, kh, kw = (int(v) for v in weight.type().sizes())
        # Absent optional inputs stay absent (the operator's defaults: no bias, a mask of 1), rather than
        # constants of the feature map's size in the file.
        optional = [] if _is_none(bias) else [bias]
        if not _is_none(mask):  # positional: a mask needs a bias before it
            optional = (optional or [g.op("Constant", value_t=torch.zeros(c_out))]) + [mask]
        return g.op("DeformConv", input, weight, offset, *optional, kernel_shape_i=[kh, kw],
                    strides_i=stride, pads_i=[padding[0], padding[1], padding[0], padding[1]],
                    dilations_i=dilation, group_i=groups, offset_group_i=offset_groups)

    register_custom_op_symbolic(OPERATOR, symbolic, DEFORM_CONV_OPSET)
    _registered = True
