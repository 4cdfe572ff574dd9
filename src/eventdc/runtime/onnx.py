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


DEFAULT_OPSET = 19  # deformable convs as ONNX's DeformConv, faster in ONNX Runtime than GridSample + MatMul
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
        changed = inline_constant_ifs(proto.graph) > 0
        onnx.checker.check_model(proto)
        if metadata:
            onnx.helper.set_model_props(proto, {k: json.dumps(v) for k, v in metadata.items()})
        if metadata or changed:
            onnx.save(proto, str(tmp))


def inline_constant_ifs(graph) -> int:
    """Replace each top-level ``If`` whose condition is a constant by the branch it always takes
    (its nodes, then an Identity per output; the condition goes where nothing else reads it); returns
    how many. Why: torch's exporter writes such Ifs (e.g. scatter_reduce's rank check, in eventdc-tiny's
    deskew), and ONNX Runtime warns about their branches' differing output shapes at every session start."""
    from onnx import helper, numpy_helper

    constants = {t.name: numpy_helper.to_array(t) for t in graph.initializer}
    for node in graph.node:
        if node.op_type == "Constant" and node.attribute and node.attribute[0].name == "value":
            constants[node.output[0]] = numpy_helper.to_array(node.attribute[0].t)
    nodes, conditions, inlined = [], set(), 0
    for node in graph.node:
        condition = constants.get(node.input[0]) if node.op_type == "If" else None
        if condition is None or condition.size != 1:
            nodes.append(node)
            continue
        branch = next(a.g for a in node.attribute if a.name == ("then_branch" if bool(condition.item()) else "else_branch"))
        nodes.extend(branch.node)
        nodes.extend(helper.make_node("Identity", [value.name], [out], name=f"{node.name}/inlined_{i}")
                     for i, (value, out) in enumerate(zip(branch.output, node.output)))
        conditions.add(node.input[0])
        inlined += 1
    if inlined:
        used = _names_read(nodes) | {o.name for o in graph.output}
        nodes = [n for n in nodes if not (n.op_type == "Constant" and n.output[0] in conditions - used)]
        del graph.node[:]
        graph.node.extend(nodes)
        for name in conditions - used:  # a condition stored as an initializer instead
            for i, t in enumerate(graph.initializer):
                if t.name == name:
                    del graph.initializer[i]
                    break
    return inlined


def _names_read(nodes) -> set[str]:
    """Every value name the nodes read, in their subgraphs too (which may read outer names)."""
    names = set()
    for node in nodes:
        names.update(node.input)
        for attribute in node.attribute:
            for sub in ([attribute.g] if attribute.HasField("g") else []) + list(attribute.graphs):
                names |= _names_read(sub.node)
    return names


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
