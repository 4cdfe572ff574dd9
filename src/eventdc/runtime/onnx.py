"""A model traced to ONNX, onnxruntime sessions on CPU, and the parity of the two.

The graph takes ``rgb`` (B×3×H×W in [0, 1]), ``sparse`` (B×1×H×W, m), ``events`` (B×C×H×W) and,
for models that use intrinsics, ``K`` (B×3×3), and returns ``pred`` (B×1×H×W, m).
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import torch
from torch import nn

from eventdc.errors import EventDCError
from eventdc.ops.deform_conv_onnx import deform_conv_operator

INPUTS = ("rgb", "sparse", "events", "K", "sparse_time")


class _Positional(nn.Module):
    """The dict-in, dict-out model as ``(rgb, sparse, events[, K]) -> pred`` for the exporter."""

    def __init__(self, model: nn.Module, names: tuple[str, ...]):
        super().__init__()
        self.model, self.names = model, names

    def forward(self, *tensors):
        return self.model(dict(zip(self.names, tensors)))["pred"]


DEFAULT_OPSET = 19  # ONNX's DeformConv (ONNX Runtime runs it about twice as fast as GridSample + MatMul)
MIN_OPSET = 17


def model_to_onnx(model: nn.Module, batch: dict, path: str | Path, opset: int = DEFAULT_OPSET, dynamic: bool = False,
                  metadata: dict | None = None) -> None:
    """Write ``model`` traced on ``batch`` (already padded to the model's multiple) to ``path``
    (atomically), checked by ``onnx.checker``; ``metadata`` goes into the model properties as JSON.
    ``dynamic``: batch, height and width axes are dynamic. From opset 19, deformable convs are
    written as ONNX's ``DeformConv``; opsets 17 and 18 get ``GridSample`` + ``MatMul``."""
    import onnx

    from eventdc.io import atomic_path

    if opset < MIN_OPSET:
        raise EventDCError(f"opset {opset} is too old: use {MIN_OPSET} or newer")
    names = tuple(n for n in INPUTS if n in batch)
    args = tuple(batch[n] for n in names)
    axes = {n: {0: "batch", 2: "height", 3: "width"} for n in names if n != "K"} if dynamic else None
    if dynamic:
        axes["pred"] = {0: "batch", 2: "height", 3: "width"}
    with atomic_path(path) as tmp, warnings.catch_warnings(), deform_conv_operator(opset):
        warnings.simplefilter("ignore")  # the TorchScript exporter's deprecation and tracer notes
        try:
            # The wrapper must be in eval mode too: the exporter restores the wrapper's mode
            # afterwards, recursively, which would leave the model training (BatchNorm updating).
            torch.onnx.export(_Positional(model, names).eval(), args, str(tmp), dynamo=False,
                              opset_version=opset, input_names=list(names), output_names=["pred"],
                              dynamic_axes=axes, do_constant_folding=True)
        except Exception as exc:
            raise EventDCError(f"ONNX export failed: {str(exc).splitlines()[0][:300]}", path) from None
        finally:
            model.eval()
        proto = onnx.load(str(tmp))
        onnx.checker.check_model(proto)
        if metadata:
            onnx.helper.set_model_props(proto, {k: json.dumps(v) for k, v in metadata.items()})
            onnx.save(proto, str(tmp))


def ort_session(path: str | Path, threads: int = 0):
    """An onnxruntime CPU session of ``path``; ``threads`` intra-op threads (0: its default)."""
    import onnxruntime as ort

    options = ort.SessionOptions()
    if threads:
        options.intra_op_num_threads = threads
    return ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])


def ort_feeds(session, batch: dict) -> dict:
    """The session's inputs from a batch (float32 numpy)."""
    return {i.name: batch[i.name].detach().cpu().numpy().astype(np.float32) for i in session.get_inputs()}
