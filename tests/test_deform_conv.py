"""eventdc.ops.deform_conv2d against torchvision's kernel: outputs, every input gradient, ONNX.

Both backends: the pure-PyTorch paths (``backend="torch"``: tiled on CPU, ``grid_sample`` elsewhere)
and the numba kernels (the default), which fall back to the former where they do not apply."""

from __future__ import annotations

import random

import numpy as np
import pytest
import torch
import torch.nn.functional as F
import torchvision.ops
from torch import Tensor

import eventdc.ops.deform_conv_tiled as tiled
from eventdc.errors import EventDCError
import eventdc.ops.deform_conv as deform_conv_module
from eventdc.ops.dispatch import without_numba
from eventdc.ops import DeformConv2d, deform_conv2d, get_default_backend, set_default_backend


def _torch(*args, **kwargs):
    """The pure-PyTorch paths, whatever the default backend."""
    return deform_conv2d(*args, backend="torch", **kwargs)


def _random_case(seed: int, groups: int | None = None, with_mask: bool = True):
    rnd = random.Random(seed)
    groups = groups or rnd.choice([1, 1, 2])
    offset_groups = rnd.choice([1, 2])
    c_in = groups * offset_groups * rnd.randint(1, 3)
    c_out = groups * rnd.randint(1, 3)
    kh, kw = rnd.randint(1, 3), rnd.randint(1, 3)
    stride, padding, dilation = [(rnd.randint(1, 2), rnd.randint(1, 2)) for _ in range(3)]
    padding = (padding[0] - 1 + rnd.randint(0, 1), padding[1] - 1 + rnd.randint(0, 1))
    n, h, w = rnd.randint(1, 2), rnd.randint(6, 13), rnd.randint(6, 13)
    ho = (h + 2 * padding[0] - dilation[0] * (kh - 1) - 1) // stride[0] + 1
    wo = (w + 2 * padding[1] - dilation[1] * (kw - 1) - 1) // stride[1] + 1
    gen = torch.Generator().manual_seed(seed)
    x = torch.randn(n, c_in, h, w, generator=gen)
    # Offsets of a few pixels, so that some samples fall outside the image.
    offset = 3 * torch.randn(n, 2 * offset_groups * kh * kw, ho, wo, generator=gen)
    mask = torch.rand(n, offset_groups * kh * kw, ho, wo, generator=gen) if with_mask else None
    weight = torch.randn(c_out, c_in // groups, kh, kw, generator=gen)
    bias = torch.randn(c_out, generator=gen)
    return (x, offset, weight, bias, mask), dict(stride=stride, padding=padding, dilation=dilation)


def _outputs_and_grads(fn, tensors, kwargs):
    leaves = [None if t is None else t.clone().requires_grad_() for t in tensors]
    x, offset, weight, bias, mask = leaves
    out = fn(x, offset, weight, bias, mask=mask, **kwargs)
    grad_out = torch.sin(torch.arange(out.numel(), dtype=out.dtype)).view_as(out)
    grads = torch.autograd.grad(out, [t for t in leaves if t is not None], grad_out)
    return [out.detach(), *grads]


def _assert_close_relative(ours, ref, tol):
    for name, a, b in zip(["out", "x", "offset", "weight", "bias", "mask"], ours, ref):
        scale = b.abs().max().clamp_min(1e-12)
        assert float((a - b).abs().max() / scale) <= tol, f"{name}: rel err {float((a - b).abs().max() / scale):.2e}"


@pytest.fixture(params=["tiled", "grid_sample"])
def cpu_path(request, monkeypatch):
    """Run a test through each pure-PyTorch path (the tiled one only serves groups == 1)."""
    monkeypatch.setattr(tiled, "MIN_CHANNELS", 1 if request.param == "tiled" else 1 << 30)
    return request.param


@pytest.mark.parametrize("seed", range(16))
def test_matches_torchvision_forward_and_all_gradients(seed, cpu_path):
    tensors, kwargs = _random_case(seed, with_mask=seed % 5 != 0)
    ref = _outputs_and_grads(torchvision.ops.deform_conv2d, tensors, kwargs)
    ours = _outputs_and_grads(_torch, tensors, kwargs)
    _assert_close_relative(ours, ref, 1e-5)


@pytest.mark.parametrize("tile_bytes", [64, 4096])
def test_tiled_path_is_exact_across_tile_boundaries(monkeypatch, tile_bytes):
    monkeypatch.setattr(tiled, "MIN_CHANNELS", 1)
    monkeypatch.setattr(tiled, "TILE_BYTES", tile_bytes)  # many tiles, some of a single row
    for seed in (3, 7, 11):
        tensors, kwargs = _random_case(seed, groups=1)
        ref = _outputs_and_grads(torchvision.ops.deform_conv2d, tensors, kwargs)
        _assert_close_relative(_outputs_and_grads(_torch, tensors, kwargs), ref, 1e-5)


def test_path_choice():
    x = torch.zeros(1, 16, 8, 8)
    assert tiled.supports(x, 1) and not tiled.supports(x, 2)  # 8 channels per offset group
    assert not tiled.supports(x[:, :1], 1) and not tiled.supports(x.half(), 1)


def test_samples_outside_the_image_read_zero(cpu_path):
    x = torch.ones(1, 1, 5, 5)
    weight = torch.ones(1, 1, 1, 1)
    offset = torch.zeros(1, 2, 5, 5)
    offset[0, 0] = 10.0  # every sample 10 rows below the image
    assert float(_torch(x, offset, weight).abs().max()) == 0.0
    offset[0, 0] = -0.5  # half a pixel up: the top row sees half of the zero border
    out = _torch(x, offset, weight)
    assert torch.allclose(out[0, 0, 0], torch.full((5,), 0.5)) and torch.allclose(out[0, 0, 1:], torch.ones(4, 5))


def test_integer_offsets_shift_the_image(cpu_path):
    x = torch.arange(30.0).view(1, 1, 5, 6)
    offset = torch.zeros(1, 2, 5, 6)
    offset[0, 1] = 1.0  # dx = +1: each output reads its right neighbour
    out = _torch(x, offset, torch.ones(1, 1, 1, 1))
    assert torch.equal(out[0, 0, :, :5], x[0, 0, :, 1:]) and float(out[0, 0, :, 5].abs().max()) == 0


def test_backend_selection_and_errors():
    tensors, kwargs = _random_case(1, groups=1)
    x, offset, weight, bias, mask = tensors
    assert get_default_backend() == "numba"
    try:
        set_default_backend("torchvision")
        out_tv = deform_conv2d(x, offset, weight, bias, mask=mask, **kwargs)
    finally:
        set_default_backend("numba")
    expected = torchvision.ops.deform_conv2d(x, offset, weight, bias, mask=mask, **kwargs)
    assert torch.equal(out_tv, expected)
    with pytest.raises(EventDCError, match="unknown deformable-conv backend"):
        set_default_backend("cuda-ext")
    with pytest.raises(EventDCError, match="offset shape"):
        deform_conv2d(x, offset[:, :, :-1], weight, bias, mask=mask, **kwargs)
    with pytest.raises(EventDCError, match="mask shape"):
        deform_conv2d(x, offset, weight, bias, mask=mask[:, :1], **kwargs)


@pytest.mark.parametrize("backend", [None, "torch"])
def test_module_at_initialisation_is_the_plain_convolution(backend):
    torch.manual_seed(0)
    for learn_mask in (True, False):
        layer = DeformConv2d(8, 6, 3, stride=2, learn_mask=learn_mask, backend=backend)
        x = torch.randn(2, 8, 11, 13)
        expected = F.conv2d(x, layer.weight, layer.bias, stride=2, padding=1)
        assert torch.allclose(layer(x), expected, atol=1e-5)
        assert float(layer.offset_predictor.weight.abs().sum()) == 0


def test_module_offsets_receive_gradients():
    torch.manual_seed(0)
    layer = DeformConv2d(4, 4, 3, guide_channels=2)
    x, guide = torch.randn(1, 4, 9, 9), torch.randn(1, 2, 9, 9)
    layer(x, guide).square().sum().backward()
    assert float(layer.offset_predictor.weight.grad.abs().sum()) > 0


def test_onnx_export_runs_in_onnxruntime(tmp_path):
    onnxruntime = pytest.importorskip("onnxruntime")
    torch.manual_seed(0)
    layer = DeformConv2d(4, 5, 3, learn_mask=True).eval()
    with torch.no_grad():  # non-zero offsets so that the export really samples off-grid
        layer.offset_predictor.weight.normal_(0, 0.3)
    x = torch.randn(1, 4, 12, 16)
    path = tmp_path / "dcn.onnx"
    torch.onnx.export(layer, (x,), str(path), input_names=["x"], output_names=["y"], opset_version=17,
                      dynamo=False)
    session = onnxruntime.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    (y_ort,) = session.run(None, {"x": x.numpy()})
    with torch.no_grad():
        y = layer(x).numpy()
    assert np.abs(y_ort - y).max() < 1e-4


class _Functional(torch.nn.Module):
    def __init__(self, names: list[str], kwargs: dict):
        super().__init__()
        self.names, self.kwargs = names, kwargs

    def forward(self, *tensors):
        named = dict(zip(self.names, tensors))
        return deform_conv2d(named["x"], named["offset"], named["weight"], named.get("bias"), mask=named.get("mask"),
                             **self.kwargs)


@pytest.mark.parametrize("case", [
    dict(mask=True, bias=True), dict(mask=False, bias=True), dict(mask=True, bias=False),
    dict(mask=False, bias=False), dict(mask=True, bias=True, stride=2, dilation=2, padding=2),
    dict(mask=True, bias=True, offset_groups=2), dict(mask=True, bias=True, groups=2)])
def test_onnx_deform_conv_operator_matches_torchvision(tmp_path, case):
    """At opset >= 19 (inside deform_conv_operator, as model_to_onnx exports) a DCN becomes ONNX's
    DeformConv, absent bias and mask stay absent inputs, and ONNX Runtime's kernel gives torchvision's
    result; at opset 17 the same call exports as GridSample."""
    onnxruntime = pytest.importorskip("onnxruntime")
    onnx = pytest.importorskip("onnx")
    from eventdc.ops.deform_conv_onnx import deform_conv_operator

    case = dict(case)
    use_mask, use_bias = case.pop("mask"), case.pop("bias")
    groups, offset_groups = case.pop("groups", 1), case.pop("offset_groups", 1)
    stride, dilation, padding = case.get("stride", 1), case.get("dilation", 1), case.setdefault("padding", 1)
    gen = torch.Generator().manual_seed(3)
    x = torch.randn(2, 8, 11, 13, generator=gen)
    ho, wo = ((s + 2 * padding - dilation * 2 - 1) // stride + 1 for s in (11, 13))
    offset = 1.5 * torch.randn(2, 2 * 9 * offset_groups, ho, wo, generator=gen)
    weight = torch.randn(6, 8 // groups, 3, 3, generator=gen)
    tensors = {"x": x, "offset": offset, "weight": weight}
    if use_bias:
        tensors["bias"] = torch.randn(6, generator=gen)
    if use_mask:
        tensors["mask"] = torch.rand(2, 9 * offset_groups, ho, wo, generator=gen)
    names, args = list(tensors), tuple(tensors.values())
    module = _Functional(names, case)
    want = torchvision.ops.deform_conv2d(x, offset, weight, tensors.get("bias"), stride=stride, padding=padding,
                                         dilation=dilation, mask=tensors.get("mask")).numpy()
    for opset, op in ((19, "DeformConv"), (17, "GridSample")):
        path = tmp_path / f"dcn{opset}.onnx"
        with deform_conv_operator(opset):
            torch.onnx.export(module, args, str(path), input_names=names, opset_version=opset, dynamo=False)
        graph = onnx.load(str(path)).graph
        assert op in {node.op_type for node in graph.node}
        if op == "DeformConv":
            (node,) = [n for n in graph.node if n.op_type == "DeformConv"]
            # x, weight, offset [, bias] [, mask]: a mask without a bias needs a zero bias before it
            assert len(node.input) == (5 if use_mask else 3 + use_bias)
        session = onnxruntime.InferenceSession(str(path), providers=["CPUExecutionProvider"])
        (got,) = session.run(None, {i.name: tensors[i.name].numpy() for i in session.get_inputs()})
        assert np.abs(got - want).max() < 1e-4 * max(1.0, np.abs(want).max()), (opset, case)


# --- backend="numba": the optional fused CPU kernels -------------------------------------------------

@pytest.fixture
def numba_calls(monkeypatch):
    """Counts the calls that really ran the numba kernels (so a silent fallback cannot pass)."""
    import eventdc.ops.deform_conv_numba as numba_path

    calls = []
    apply = numba_path.NumbaDeformConv2d.apply
    monkeypatch.setattr(numba_path.NumbaDeformConv2d, "apply", lambda *a: calls.append(1) or apply(*a))
    return calls


def _numba(*args, **kwargs):
    return deform_conv2d(*args, backend="numba", **kwargs)


def _snap_to_grid(offset: Tensor, seed: int) -> Tensor:
    """Round a random half of the offsets to whole or half pixels: samples on exact integer rows or
    columns (the one-sided position gradient) and on the image border at -1 and H."""
    gen = torch.Generator().manual_seed(seed)
    snap = torch.rand(offset.shape, generator=gen) < 0.5
    return torch.where(snap, torch.round(offset * 2) / 2, offset)


@pytest.mark.parametrize("seed", range(6))
def test_tiled_path_matches_torchvision_on_the_pixel_grid(seed, monkeypatch):
    """Zero offsets (every DCN at initialisation: the padded border taps sit exactly on -1) and
    offsets snapped to whole and half pixels: torchvision's one-sided position gradient. (The
    grid_sample path's position gradient may take the other side there: docs/model.md.)"""
    monkeypatch.setattr(tiled, "MIN_CHANNELS", 1)
    (x, offset, weight, bias, mask), kwargs = _random_case(seed, groups=1, with_mask=seed % 2 == 0)
    offset = torch.zeros_like(offset) if seed < 2 else _snap_to_grid(offset, seed)
    tensors = (x, offset, weight, bias, mask)
    ref = _outputs_and_grads(torchvision.ops.deform_conv2d, tensors, kwargs)
    ours = _outputs_and_grads(_torch, tensors, kwargs)
    _assert_close_relative(ours, ref, 1e-5)


@pytest.mark.parametrize("seed", range(12))
def test_numba_backend_matches_torchvision(seed, numba_calls, monkeypatch):
    import eventdc.ops.deform_conv_numba as numba_path

    if seed % 3 == 0:  # many tiles, some of a single output pixel, split over the thread chunks
        monkeypatch.setattr(numba_path, "TILE_BYTES", 64 if seed % 2 else 4096)
        monkeypatch.setattr(numba_path, "FORWARD_TILE_BYTES", 4096 if seed % 2 else 64)
    # The forward's two schedules: worker threads, or the calling thread (small convolutions).
    monkeypatch.setattr(numba_path, "SERIAL_COLUMN_VALUES", 0 if seed % 4 < 2 else 1 << 62)
    (x, offset, weight, bias, mask), kwargs = _random_case(seed, groups=1, with_mask=seed % 4 != 1)
    if seed % 2:
        offset = _snap_to_grid(offset, seed)
    if seed >= 8:  # more channels and offset groups: full vector loops, 3 groups of 8 channels
        gen = torch.Generator().manual_seed(seed)
        x = torch.randn(x.shape[0], 24, *x.shape[2:], generator=gen)
        weight = torch.randn(weight.shape[0], 24, *weight.shape[2:], generator=gen)
        offset = torch.cat([offset] * 3, 1) + torch.randn(offset.shape[0], 3 * offset.shape[1], *offset.shape[2:],
                                                          generator=gen)
        mask = None if mask is None else torch.rand(mask.shape[0], 3 * mask.shape[1], *mask.shape[2:], generator=gen)
    tensors = (x, offset, weight, bias, mask)
    ref = _outputs_and_grads(torchvision.ops.deform_conv2d, tensors, kwargs)
    ours = _outputs_and_grads(_numba, tensors, kwargs)
    assert numba_calls, "the numba kernels did not run"
    _assert_close_relative(ours, ref, 1e-5)


@pytest.mark.parametrize("serial_forward", [False, True])
def test_numba_backend_large_offsets_and_batch(serial_forward, numba_calls, monkeypatch):
    """Batch of 3, 32 channels, offsets up to ~8 px: many samples leave the image on every side."""
    import eventdc.ops.deform_conv_numba as numba_path

    monkeypatch.setattr(numba_path, "SERIAL_COLUMN_VALUES", 1 << 62 if serial_forward else 0)
    gen = torch.Generator().manual_seed(5)
    x = torch.randn(3, 32, 10, 14, generator=gen)
    offset = 4 * torch.randn(3, 18, 10, 14, generator=gen)
    offset[:, :, :2] += 9.0  # the top rows sample far below the image
    mask = torch.rand(3, 9, 10, 14, generator=gen)
    weight, bias = torch.randn(16, 32, 3, 3, generator=gen), torch.randn(16, generator=gen)
    tensors, kwargs = (x, offset, weight, bias, mask), dict(stride=1, padding=1, dilation=1)
    ref = _outputs_and_grads(torchvision.ops.deform_conv2d, tensors, kwargs)
    _assert_close_relative(_outputs_and_grads(_numba, tensors, kwargs), ref, 1e-5)
    assert len(numba_calls) == 1


@pytest.mark.parametrize("serial_forward", [False, True])
def test_numba_backend_channels_last_matches_torchvision(serial_forward, numba_calls, monkeypatch):
    """Channels-last input, offsets, mask and weight (EventDC's layout): the table is a row copy and the
    output is written channels-last, with the values and gradients of torchvision's NCHW call."""
    import eventdc.ops.deform_conv_numba as numba_path

    monkeypatch.setattr(numba_path, "SERIAL_COLUMN_VALUES", 1 << 62 if serial_forward else 0)
    monkeypatch.setattr(numba_path, "FORWARD_TILE_BYTES", 4096)  # several tiles per image
    gen = torch.Generator().manual_seed(9)
    x = torch.randn(2, 24, 11, 13, generator=gen)
    offset, mask = 3 * torch.randn(2, 18, 11, 13, generator=gen), torch.rand(2, 9, 11, 13, generator=gen)
    weight, bias = torch.randn(16, 24, 3, 3, generator=gen), torch.randn(16, generator=gen)
    tensors, kwargs = (x, offset, weight, bias, mask), dict(stride=1, padding=1, dilation=1)
    ref = _outputs_and_grads(torchvision.ops.deform_conv2d, tensors, kwargs)
    last = [t.contiguous(memory_format=torch.channels_last) if t.dim() == 4 else t for t in tensors]
    ours = _outputs_and_grads(_numba, last, kwargs)
    assert ours[0].is_contiguous(memory_format=torch.channels_last)
    _assert_close_relative(ours, ref, 1e-5)
    assert len(numba_calls) == 1


@pytest.mark.parametrize("keep_scratch", [True, False])
def test_numba_backend_reuses_scratch_buffers_across_shapes(keep_scratch, numba_calls, monkeypatch):
    """Scratch buffers (table, gradient tables, columns) outlive a call: a larger case, then a
    smaller one with other channels (stale data beyond the new table's border), then the first
    again must all match torchvision, whether the buffers are kept or (over the cap) not."""
    import eventdc.ops.deform_conv_numba as numba_path

    monkeypatch.setattr(numba_path, "_scratch", numba_path._Scratch())
    if not keep_scratch:
        monkeypatch.setattr(numba_path, "SCRATCH_BYTES", 0)
    gen = torch.Generator().manual_seed(11)

    def case(c, h, w):
        tensors = (100 * torch.randn(2, c, h, w, generator=gen), 2 * torch.randn(2, 18, h, w, generator=gen),
                   torch.randn(c, c, 3, 3, generator=gen), torch.randn(c, generator=gen),
                   torch.rand(2, 9, h, w, generator=gen))
        return tensors, dict(stride=1, padding=1, dilation=1)

    for c, h, w in [(8, 12, 15), (5, 7, 9), (8, 12, 15)]:
        tensors, kwargs = case(c, h, w)
        ref = _outputs_and_grads(torchvision.ops.deform_conv2d, tensors, kwargs)
        _assert_close_relative(_outputs_and_grads(_numba, tensors, kwargs), ref, 1e-5)
    assert len(numba_calls) == 3
    # (This thread's buffers; the tiles' columns live in the worker threads' own.)
    kept = {name for name, _ in numba_path._scratch.buffers}
    assert kept >= {"table", "grad_tables"} if keep_scratch else kept == set()


def test_numba_forward_schedule_rule():
    """Single-threaded: always the calling thread; else by the values the workers would share."""
    from eventdc.ops.deform_conv_numba import SERIAL_COLUMN_VALUES, _Plan

    def plan(c, h, w):
        x, weight = torch.zeros(1, c, h, w), torch.zeros(c, c, 3, 3)
        return _Plan(x, torch.zeros(1, 18, h, w), None, weight, (1, 1), (1, 1), (1, 1))

    small, large = plan(64, 64, 192), plan(32, 128, 256)  # 7.1 M and 9.4 M column values
    assert SERIAL_COLUMN_VALUES == 8 << 20  # 8.4 M
    assert small.serial_forward(1) and large.serial_forward(1)
    assert small.serial_forward(2) and small.serial_forward(64)  # 3.5 M and 7.0 M to share
    assert large.serial_forward(2) and not large.serial_forward(64)  # 4.7 M and 9.3 M


@pytest.mark.parametrize("serial_forward", [False, True])
@pytest.mark.parametrize("threads", [1, 2])
def test_numba_backend_thread_counts_agree(threads, serial_forward, numba_calls, monkeypatch):
    import eventdc.ops.deform_conv_numba as numba_path

    monkeypatch.setattr(numba_path, "SERIAL_COLUMN_VALUES", 1 << 62 if serial_forward else 0)
    tensors, kwargs = _random_case(7, groups=1)
    ref = _outputs_and_grads(torchvision.ops.deform_conv2d, tensors, kwargs)
    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        ours = _outputs_and_grads(_numba, tensors, kwargs)
        assert torch.get_num_threads() == threads  # the op restores the caller's thread count
    finally:
        torch.set_num_threads(previous)
    _assert_close_relative(ours, ref, 1e-5)
    assert numba_calls


@pytest.mark.parametrize("layout", ["strided", "channels_last"])
@pytest.mark.parametrize("parallel", [False, True])
def test_numba_table_is_the_zero_bordered_channels_last_input(parallel, layout):
    """The kernels' table (N, H+2, W+2, C) from a non-contiguous input (the numba kernel's transpose) and
    from a channels-last one (a row copy), on the calling thread and split among the workers, against
    numpy's transpose and pad."""
    import numpy as np

    import eventdc.ops.deform_conv_numba as numba_path

    gen = torch.Generator().manual_seed(3)
    x = torch.randn(2, 13, 18, 20, generator=gen)[:, :, :, ::2]  # strided: 2×13×18×10 (two row ranges)
    if layout == "channels_last":
        x = x.contiguous(memory_format=torch.channels_last)
    offset, weight = torch.zeros(2, 18, 18, 10), torch.zeros(4, 13, 3, 3)
    plan = numba_path._Plan(x, offset, None, weight, (1, 1), (1, 1), (1, 1))
    previous = torch.get_num_threads()
    torch.set_num_threads(2)  # two workers, one row range each, whatever the machine
    try:
        with numba_path._workers.active():
            table = plan.table(x, parallel=parallel)
    finally:
        torch.set_num_threads(previous)
    expected = np.pad(x.numpy().transpose(0, 2, 3, 1), ((0, 0), (1, 1), (1, 1), (0, 0)))
    np.testing.assert_array_equal(table, expected)


def test_numba_backend_gradcheck_float64(numba_calls):
    gen = torch.Generator().manual_seed(0)

    def leaves(*shapes, scale=1.0):
        return [(scale * torch.randn(*s, dtype=torch.float64, generator=gen)).requires_grad_() for s in shapes]

    # 2 offset groups, a mask, stride/padding/dilation: output 4x6.
    x, offset, weight, bias = leaves((2, 4, 5, 6), (2, 16, 4, 6), (3, 4, 2, 2), (3,))
    mask = torch.rand(2, 8, 4, 6, dtype=torch.float64, generator=gen, requires_grad=True)
    assert torch.autograd.gradcheck(
        lambda *t: _numba(*t[:4], stride=(1, 1), padding=(0, 1), dilation=(1, 2), mask=t[4]),
        (x, offset, weight, bias, mask))
    # DCNv1 (no mask), stride 2: output 3x4.
    x, offset, weight = leaves((1, 3, 5, 6), (1, 8, 3, 4), (2, 3, 2, 2))
    with torch.no_grad():
        offset.mul_(1.5)
    assert torch.autograd.gradcheck(lambda *t: _numba(*t, stride=2, padding=1), (x, offset, weight))
    assert len(numba_calls) > 2


def test_numba_backend_falls_back_where_it_does_not_apply(numba_calls):
    tensors, kwargs = _random_case(2, groups=2)  # conv groups > 1: the pure-PyTorch paths
    ref = _outputs_and_grads(torchvision.ops.deform_conv2d, tensors, kwargs)
    _assert_close_relative(_outputs_and_grads(_numba, tensors, kwargs), ref, 1e-5)
    tensors, kwargs = _random_case(3, groups=1)
    x, offset, weight, bias, mask = (t.to(torch.bfloat16) for t in tensors)
    assert deform_conv2d(x, offset, weight, bias, mask=mask, backend="numba", **kwargs).dtype == torch.bfloat16
    assert not numba_calls
    from eventdc.ops.deform_conv_numba import supports

    x32, x64 = torch.zeros(1, 4, 5, 5), torch.zeros(1, 4, 5, 5, dtype=torch.float64)
    assert supports(x32, 1, x32, None, x32) and supports(x64, 1, x64)
    assert not supports(x32, 2) and not supports(x64, 1, x32) and not supports(x32.half(), 1)


def test_numba_backend_selection(numba_calls):
    torch.manual_seed(0)
    layer = DeformConv2d(8, 6, 3, backend="numba")
    with torch.no_grad():
        layer.offset_predictor.weight.normal_(0, 0.3)
    x = torch.randn(2, 8, 9, 11)
    expected = DeformConv2d(8, 6, 3, backend="torchvision")
    expected.load_state_dict(layer.state_dict())
    assert torch.allclose(layer(x), expected(x), atol=1e-5) and len(numba_calls) == 1
    layer.backend = None  # the default: numba
    assert torch.allclose(layer(x), expected(x), atol=1e-5) and len(numba_calls) == 2
    try:
        set_default_backend("torch")
        assert torch.allclose(layer(x), expected(x), atol=1e-5) and len(numba_calls) == 2
    finally:
        set_default_backend("numba")
    # .sum().backward() hands the kernel an expanded (stride-0) output gradient.
    layer(x).sum().backward()
    expected(x).sum().backward()
    for ours, ref in zip(layer.parameters(), expected.parameters()):
        assert torch.allclose(ours.grad, ref.grad, rtol=1e-4, atol=1e-5)


def test_numba_backend_onnx_export_uses_grid_sample(tmp_path, numba_calls):
    onnx = pytest.importorskip("onnx")
    layer = DeformConv2d(4, 5, 3, backend="numba").eval()
    path = tmp_path / "dcn.onnx"
    torch.onnx.export(layer, (torch.randn(1, 4, 8, 8),), str(path), opset_version=17, dynamo=False)
    assert "GridSample" in {node.op_type for node in onnx.load(str(path)).graph.node}
    assert not numba_calls


# --- numba, the default, against the pure-PyTorch paths it falls back to ------------------------------

@pytest.mark.parametrize("seed", range(8))
def test_numba_default_matches_the_pure_pytorch_paths(seed, cpu_path, numba_calls):
    """The default backend (numba on CPU) against ``backend="torch"`` through each of its paths:
    the output and every gradient (input, offset, weight, bias, mask) to 1e-5."""
    (x, offset, weight, bias, mask), kwargs = _random_case(seed, groups=1, with_mask=seed % 3 != 0)
    if seed % 2 and cpu_path == "tiled":  # (grid_sample's position gradient may take the other side there)
        offset = _snap_to_grid(offset, seed)
    tensors = (x, offset, weight, bias, mask)
    ref = _outputs_and_grads(_torch, tensors, kwargs)
    assert not numba_calls
    ours = _outputs_and_grads(deform_conv2d, tensors, kwargs)  # no backend named: the default
    assert numba_calls, "the default did not run the numba kernels"
    _assert_close_relative(ours, ref, 1e-5)


def test_default_falls_back_to_pure_pytorch_without_numba(numba_calls, monkeypatch):
    """Where numba cannot be imported the default (and backend="numba") runs the pure-PyTorch paths."""
    tensors, kwargs = _random_case(4, groups=1)
    ref = _outputs_and_grads(_torch, tensors, kwargs)
    with without_numba("deform_conv_numba"):  # as after a failed import
        assert deform_conv_module.numba_kernels() is None
        for fn in (deform_conv2d, lambda *a, **k: deform_conv2d(*a, backend="numba", **k)):
            ours = _outputs_and_grads(fn, tensors, kwargs)
            assert all(torch.equal(a, b) for a, b in zip(ours, ref))  # the very same computation
    assert not numba_calls


def test_default_falls_back_off_cpu(numba_calls):
    """Tensors on another device (here "meta", which computes shapes only) take the grid_sample path."""
    x, offset = torch.empty(2, 8, 9, 11, device="meta"), torch.empty(2, 18, 9, 11, device="meta")
    weight, mask = torch.empty(6, 8, 3, 3, device="meta"), torch.empty(2, 9, 9, 11, device="meta")
    out = deform_conv2d(x, offset, weight, padding=1, mask=mask)
    assert out.device.type == "meta" and out.shape == (2, 6, 9, 11) and not numba_calls


def test_default_module_exports_to_onnx_through_grid_sample(tmp_path, numba_calls):
    """Tracing (ONNX export) of a default layer takes the grid_sample path, and the file matches the
    numba kernels that run it in PyTorch."""
    onnxruntime = pytest.importorskip("onnxruntime")
    onnx = pytest.importorskip("onnx")
    torch.manual_seed(1)
    layer = DeformConv2d(16, 8, 3).eval()
    with torch.no_grad():
        layer.offset_predictor.weight.normal_(0, 0.3)
    x = torch.randn(1, 16, 10, 12)
    path = tmp_path / "dcn.onnx"
    torch.onnx.export(layer, (x,), str(path), input_names=["x"], output_names=["y"], opset_version=17, dynamo=False)
    assert not numba_calls and "GridSample" in {node.op_type for node in onnx.load(str(path)).graph.node}
    (y_ort,) = onnxruntime.InferenceSession(str(path), providers=["CPUExecutionProvider"]).run(None, {"x": x.numpy()})
    with torch.no_grad():
        y = layer(x)
    assert numba_calls and np.abs(y_ort - y.numpy()).max() < 1e-4


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_columns_times_weight_is_the_tap_major_matmul(dtype):
    # The columns' rows are (tap, channel) with the channel fastest, as both CPU paths write them;
    # the product must equal the plain matmul with the weights laid out the same way, written into
    # strided rows of a larger output (as the tiles of an NCHW output are), bias included.
    gen = torch.Generator().manual_seed(3)
    c_out, c, kh, kw, t, rows = 5, 3, 3, 2, 7, 11
    weight = torch.randn(c_out, c, kh, kw, generator=gen, dtype=dtype)
    bias = torch.randn(c_out, generator=gen, dtype=dtype)
    cols = torch.randn(t, kh * kw * c, generator=gen, dtype=dtype)
    out = torch.full((c_out, rows), float("nan"), dtype=dtype)
    tiled.columns_times_weight(cols, tiled.tap_major_weight(weight), bias, out[:, 2:2 + t])
    taps = cols.view(t, kh, kw, c)
    expected = torch.einsum("ocyx,tyxc->ot", weight, taps) + bias[:, None]
    torch.testing.assert_close(out[:, 2:2 + t], expected, rtol=1e-5, atol=1e-5)
    assert out[:, :2].isnan().all() and out[:, 2 + t:].isnan().all()  # nothing outside the tile written
    tiled.columns_times_weight(cols, tiled.tap_major_weight(weight), None, out[:, :t])
    torch.testing.assert_close(out[:, :t], expected - bias[:, None], rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_matmul_is_the_plain_product(dtype):
    # The backward's two products per tile, with their operands' layouts: a tile of the output gradient's
    # rows (strided), transposed, times the weights; and that tile times the columns. float32 goes through
    # oneDNN where torch has it (so a torch build that drops the op still passes, on torch.mm), float64 is
    # torch.mm itself.
    gen = torch.Generator().manual_seed(4)
    c_out, kc, length, lo, hi = 24, 9 * 16, 300, 40, 177
    grad_rows = torch.randn(c_out, length, generator=gen, dtype=dtype)
    weight_kc = torch.randn(c_out, kc, generator=gen, dtype=dtype)
    cols = torch.randn(hi - lo, kc, generator=gen, dtype=dtype)
    g_out = grad_rows[:, lo:hi]
    for a, b in ((g_out.t(), weight_kc), (g_out, cols)):
        ours, expected = tiled.matmul(a, b), a.double() @ b.double()
        assert ours.dtype == dtype and ours.shape == expected.shape and ours.is_contiguous()
        torch.testing.assert_close(ours.double(), expected, rtol=1e-5, atol=1e-5)
        if dtype == torch.float64:
            assert torch.equal(ours, torch.mm(a, b))
    if torch.backends.mkldnn.is_available():
        assert tiled._LINEAR is not None, "this torch has oneDNN but not its linear op: the fast path is untested"


def test_numba_input_gradient_reduction_is_the_summed_cropped_transpose():
    # The per-worker input-gradient tables (P, H+2, W+2, C) summed in order, cropped and laid out as (C, H, W),
    # over two row ranges and a width that is not a multiple of the 16-pixel block.
    import numpy as np

    import eventdc.ops.deform_conv_numba as numba_path

    rng = np.random.default_rng(5)
    parts = rng.standard_normal((3, 9 + 2, 37 + 2, 24)).astype(np.float32)
    dst = np.full((24, 9, 37), np.nan, np.float32)
    numba_path._channels_first_rows(parts, dst, 0, 4)
    numba_path._channels_first_rows(parts, dst, 4, 9)
    expected = ((parts[0] + parts[1]) + parts[2])[1:-1, 1:-1].transpose(2, 0, 1)
    np.testing.assert_array_equal(dst, expected)
