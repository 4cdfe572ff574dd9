"""The residual head and the weight-free depth operations it stands on (models/heads.py, propagation.py)."""

from __future__ import annotations

import math

import pytest
import torch

from eventdc.errors import EventDCError
from eventdc.models import build_model
from eventdc.models.fusion import LDF
from eventdc.models.propagation import closest_depth_fill, convex_propagate, depth_fill, neighbours_3x3


def _sample(b=2, h=64, w=96, density=0.05, seed=0):
    g = torch.Generator().manual_seed(seed)
    sparse = (torch.rand(b, 1, h, w, generator=g) * 40 + 2) * (torch.rand(b, 1, h, w, generator=g) < density)
    sample = {"rgb": torch.rand(b, 3, h, w, generator=g), "sparse": sparse, "events": torch.randn(b, 5, h, w, generator=g)}
    sample["sparse_time"] = -0.1 * torch.rand(b, 1, h, w, generator=g) * (sparse > 0)  # for eventdc-tiny's deskew
    sample["K"] = torch.tensor([[w, 0.0, (w - 1) / 2], [0.0, w, (h - 1) / 2], [0.0, 0.0, 1.0]]).expand(b, 3, 3)
    return sample


def test_closest_fill_closed_form():
    sparse = torch.zeros(1, 1, 8, 8)
    sparse[0, 0, 1, 1] = 20.0  # cell (0, 0) of the 2x2 grid of 4x4 cells
    sparse[0, 0, 2, 2] = 5.0   # same cell, closer: wins the whole cell
    sparse[0, 0, 6, 6] = 10.0  # cell (1, 1)
    fill, has_points = closest_depth_fill(sparse, levels=3)
    assert has_points.item() == 1.0
    assert fill[0, 0, 1, 1] == 20.0 and fill[0, 0, 2, 2] == 5.0 and fill[0, 0, 6, 6] == 10.0  # points kept
    assert fill[0, 0, 0, 0] == 20.0 and fill[0, 0, 7, 7] == 10.0  # an empty pixel: its 2x2 cell's point
    assert fill[0, 0, 0, 3] == 5.0  # an empty 2x2 cell: the closest point of its 4x4 cell
    # The 8x8 top cell holds both: the closest (5 m) reaches every pixel left empty below it.
    assert fill[0, 0, 0, 7] == 5.0 and fill[0, 0, 7, 0] == 5.0
    none, has_none = closest_depth_fill(torch.zeros(1, 1, 8, 8), levels=3)
    assert has_none.item() == 0.0 and not none.any()


def test_closest_fill_top_level_gaps_take_the_mean_inverse_depth():
    sparse = torch.zeros(1, 1, 4, 8)
    sparse[0, 0, 0, 0], sparse[0, 0, 0, 4] = 2.0, 4.0  # two 4x4 top cells, both occupied
    fill, _ = closest_depth_fill(sparse, levels=2)
    assert fill[0, 0, 3, 3] == 2.0 and fill[0, 0, 3, 7] == 4.0
    sparse = torch.zeros(1, 1, 4, 12)
    sparse[0, 0, 0, 0], sparse[0, 0, 0, 4] = 2.0, 4.0  # third top cell empty
    fill, _ = closest_depth_fill(sparse, levels=2)
    torch.testing.assert_close(fill[0, 0, :, 8:], torch.full((4, 4), 1 / ((1 / 2 + 1 / 4) / 2)))


def test_mean_fill_closed_form():
    sparse = torch.zeros(1, 1, 8, 8)
    sparse[0, 0, 1, 1], sparse[0, 0, 2, 2] = 20.0, 5.0  # one 4x4 cell, two 2x2 cells of it
    sparse[0, 0, 0, 1] = 4.0  # the 2x2 cell of (1, 1) holds two points: 20 m and 4 m
    sparse[0, 0, 6, 6] = 10.0
    fill, has_points = depth_fill(sparse, "mean", levels=3)
    assert has_points.item() == 1.0
    assert fill[0, 0, 1, 1] == 20.0 and fill[0, 0, 0, 1] == 4.0 and fill[0, 0, 6, 6] == 10.0  # points kept
    # An empty pixel of a 2x2 cell with points: their mean inverse depth, not the closest.
    torch.testing.assert_close(fill[0, 0, 0, 0], torch.tensor(1 / ((1 / 20 + 1 / 4) / 2)))
    assert fill[0, 0, 3, 3] == 5.0 and fill[0, 0, 7, 7] == 10.0
    # An empty 2x2 cell: the mean over all three points of its 4x4 cell.
    torch.testing.assert_close(fill[0, 0, 0, 3], torch.tensor(1 / ((1 / 20 + 1 / 4 + 1 / 5) / 3)))
    # The 8x8 top cell's mean (four points) reaches the empty 4x4 cells.
    torch.testing.assert_close(fill[0, 0, 0, 7], torch.tensor(1 / ((1 / 20 + 1 / 4 + 1 / 5 + 1 / 10) / 4)))
    closest, _ = depth_fill(sparse, "closest", levels=3)
    assert closest[0, 0, 0, 0] == 4.0  # where the closest fill takes the nearer point
    none, has_none = depth_fill(torch.zeros(1, 1, 8, 8), "mean", levels=3)
    assert has_none.item() == 0.0 and not none.any()
    with pytest.raises(ValueError, match="unknown fill 'median'"):
        depth_fill(sparse, "median")


@pytest.fixture(params=["numba", "torch"])
def propagation_path(request, monkeypatch):
    """Runs a test on the numba kernel (counting its calls, so a silent fallback cannot pass) and on the
    pure-PyTorch path (numba made unimportable)."""
    import eventdc.ops.propagation_numba as kernels
    from eventdc.ops.dispatch import without_numba

    calls = []
    propagate = kernels.propagate
    monkeypatch.setattr(kernels, "propagate", lambda *a: calls.append(1) or propagate(*a))
    if request.param == "torch":
        with without_numba("propagation_numba"):
            yield request.param
    else:
        yield request.param
    assert bool(calls) == (request.param == "numba")


def test_convex_propagation_keeps_constants_and_positivity(propagation_path):
    g = torch.Generator().manual_seed(1)
    const = torch.full((1, 1, 9, 11), 7.0)
    logits = torch.randn(1, 9, 9, 11, generator=g) * 3
    torch.testing.assert_close(convex_propagate(const, logits, 10), const)
    initial = torch.rand(1, 1, 9, 11, generator=g) + 1e-3
    out = convex_propagate(initial, logits, 10)
    assert out.min() >= initial.min() - 1e-6 and out.max() <= initial.max() + 1e-6  # a convex combination
    # One step by hand, against the unfold-based neighbourhood.
    w = torch.softmax(logits, 1)
    padded = torch.nn.functional.pad(initial, (1, 1, 1, 1), mode="replicate")
    neighbours = neighbours_3x3(padded)[..., 1:-1, 1:-1]  # replicate-padded neighbourhood, by unfold
    by_hand = w[:, :1] * initial + (w[:, 1:] * neighbours).sum(1, keepdim=True)
    torch.testing.assert_close(convex_propagate(initial, logits, 1), by_hand)
    anchor, weight = torch.full_like(initial, 3.0), torch.zeros_like(initial)
    weight[0, 0, 4, 5] = 1.0
    assert convex_propagate(initial, logits, 4, anchor, weight)[0, 0, 4, 5] == 3.0


def test_dilated_propagation_reads_neighbours_d_pixels_away(monkeypatch):
    import eventdc.ops.propagation_numba as kernels

    calls = []
    propagate = kernels.propagate
    monkeypatch.setattr(kernels, "propagate", lambda *a: calls.append(1) or propagate(*a))
    g = torch.Generator().manual_seed(3)
    initial = torch.rand(1, 1, 9, 11, generator=g) + 1e-3
    logits = torch.randn(1, 9, 9, 11, generator=g) * 3
    w = torch.softmax(logits, 1)

    def by_hand(h, d):  # one step over the replicate-padded neighbourhood d px away, by a dilated unfold
        padded = torch.nn.functional.pad(h, (d, d, d, d), mode="replicate")
        patches = torch.nn.functional.unfold(padded, 3, dilation=d).view(1, 9, 9, 11)
        neighbours = torch.cat((patches[:, :4], patches[:, 5:]), 1)
        return w[:, :1] * initial + (w[:, 1:] * neighbours).sum(1, keepdim=True)

    torch.testing.assert_close(convex_propagate(initial, logits, 1, dilations=(3,)), by_hand(initial, 3))
    # Dilations cycle over the steps: 1, 2, 1.
    want = by_hand(by_hand(by_hand(initial, 1), 2), 1)
    torch.testing.assert_close(convex_propagate(initial, logits, 3, dilations=(1, 2)), want)
    assert not calls  # the numba kernel computes 3x3 steps only; dilated ones run in PyTorch
    convex_propagate(initial, logits, 3, dilations=(1,))
    assert calls
    with pytest.raises(ValueError, match="dilations"):
        convex_propagate(initial, logits, 3, dilations=(0,))
    model = build_model("eventdc-tiny", propagation_dilations=[1, 2, 4])
    assert model.residual_head.propagation_dilations == (1, 2, 4)
    with pytest.raises(EventDCError, match="propagation_dilations"):
        build_model("eventdc-tiny", propagation_dilations=[])


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_numba_propagation_equals_the_pure_pytorch_path(dtype, monkeypatch):
    """The kernel runs the fallback's steps in the same order: equal results, with and without anchors,
    per image of a batch; and where a gradient is wanted the pure-PyTorch path runs (autograd)."""
    import eventdc.ops.propagation_numba as kernels
    from eventdc.ops.dispatch import without_numba

    g = torch.Generator().manual_seed(2)
    initial = (torch.rand(2, 1, 13, 17, generator=g) * 30 + 1).to(dtype)
    logits = (torch.randn(2, 9, 13, 17, generator=g) * 2).to(dtype)
    anchor = (torch.rand(2, 1, 13, 17, generator=g) * 30 + 1).to(dtype) * (torch.rand(2, 1, 13, 17, generator=g) < 0.2)
    weight = torch.rand(2, 1, 13, 17, generator=g).to(dtype) * (anchor > 0)
    fast = [convex_propagate(initial, logits, 12, anchor, weight), convex_propagate(initial, logits, 5)]
    with without_numba("propagation_numba"):
        reference = [convex_propagate(initial, logits, 12, anchor, weight), convex_propagate(initial, logits, 5)]
    for got, want in zip(fast, reference):
        torch.testing.assert_close(got, want, rtol=1e-6 if dtype == torch.float32 else 1e-12, atol=0)
    calls = []
    monkeypatch.setattr(kernels, "propagate", lambda *a: calls.append(1))
    logits.requires_grad_(True)
    convex_propagate(initial, logits, 3, anchor, weight).sum().backward()
    assert not calls and logits.grad is not None and logits.grad.abs().sum() > 0


def test_transposed_conv_by_parities_equals_conv_transpose(tmp_path):
    """The head's 4x4 stride-2 transposed conv as a 2x2 conv and an interleave: ConvTranspose2d's output
    and gradients eagerly, and its output from the form ONNX export traces, run in ONNX Runtime."""
    onnxruntime = pytest.importorskip("onnxruntime")
    from eventdc.models.heads import transposed_conv4x4_s2

    torch.manual_seed(4)
    conv = torch.nn.ConvTranspose2d(5, 7, 4, 2, 1)
    x = torch.randn(2, 5, 6, 9, requires_grad=True)
    want = conv(x)
    got = transposed_conv4x4_s2(x, conv)
    torch.testing.assert_close(got, want, rtol=1e-5, atol=1e-5)
    grad = torch.randn_like(want)
    for g_got, g_want in zip(torch.autograd.grad(got, (x, conv.weight, conv.bias), grad),
                             torch.autograd.grad(want, (x, conv.weight, conv.bias), grad)):
        torch.testing.assert_close(g_got, g_want, rtol=1e-5, atol=1e-5)

    class ByParities(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.conv = conv

        def forward(self, x):
            return transposed_conv4x4_s2(x, self.conv)

    path = tmp_path / "head.onnx"
    torch.onnx.export(ByParities().eval(), (x.detach(),), str(path), input_names=["x"], opset_version=17, dynamo=False)
    (exported,) = onnxruntime.InferenceSession(str(path), providers=["CPUExecutionProvider"]).run(
        None, {"x": x.detach().numpy()})
    torch.testing.assert_close(torch.from_numpy(exported), want.detach(), rtol=1e-5, atol=1e-5)
    with pytest.raises(ValueError, match="4x4 stride-2"):  # another transposed conv is not silently miscomputed
        transposed_conv4x4_s2(x, torch.nn.ConvTranspose2d(5, 7, 3, 2, 1))


def test_guide_stem_zero_planes_leave_the_conv_unchanged():
    from eventdc.models.heads import GuideStem

    torch.manual_seed(5)
    stem = GuideStem(13, 6)
    assert stem.zero_planes == 3
    inputs = [torch.randn(2, 3, 16, 20), torch.randn(2, 10, 16, 20)]
    want = torch.relu(stem.conv[0](torch.cat(inputs, 1)))
    torch.testing.assert_close(stem(inputs), want, rtol=1e-5, atol=1e-6)
    assert GuideStem(16, 6).zero_planes == 0


def test_ldf_is_the_identity_at_initialisation():
    torch.manual_seed(0)
    for events in (8, None):
        ldf = LDF(16, events)
        d = torch.randn(2, 16, 12, 10)
        out, mask = ldf(d, torch.randn(2, 8, 12, 10) if events else None)
        torch.testing.assert_close(out, d, atol=1e-5, rtol=1e-5)


@pytest.mark.parametrize("steps", [0, 4])
def test_residual_head_keeps_the_measured_depth_and_stays_positive(steps):
    torch.manual_seed(0)
    x = _sample()
    # Without the deskew, which moves the points (test_deskew_starts_as_the_identity_...)
    kept = build_model("eventdc-tiny", head="residual", propagation_steps=steps, lidar_trust=False, motion_fill=0,
                       deskew_max_px=0).eval()
    with torch.no_grad():
        for p in kept.residual_head.out.parameters():  # an arbitrary, non-zero head
            p.normal_(0, 0.5)
        out = kept(x)
    measured = x["sparse"] > 0
    torch.testing.assert_close(out["pred"][measured], x["sparse"][measured])
    assert (out["pred"] > 0).all()
    for empty in ({"sparse": torch.zeros_like(x["sparse"])}, {"events": torch.zeros_like(x["events"])}):
        with torch.no_grad():
            pred = kept({**x, **empty})["pred"]
        assert torch.isfinite(pred).all() and (pred > 0).all()


def test_residual_head_starts_from_the_fill_with_the_lidar_trusted():
    torch.manual_seed(0)
    x = _sample(density=0.02)
    model = build_model("eventdc-tiny", head="residual", motion_fill=0).eval()
    with torch.no_grad():
        out = model(x)
    fill, _ = closest_depth_fill(x["sparse"] / model.config.depth_scale)
    empty = x["sparse"] == 0
    torch.testing.assert_close(out["initial"][empty], (fill * model.config.depth_scale)[empty])
    torch.testing.assert_close(out["lidar_trust"][~empty], torch.full_like(out["pred"][~empty], torch.sigmoid(
        torch.tensor(3.0)).item()))


def test_residual_head_trust_learns_to_move_a_wrong_point():
    """A LiDAR point far from the truth loses the model's trust after a few steps."""
    torch.manual_seed(0)
    x = _sample(b=2, h=64, w=64, density=0.0)
    x["sparse"][:, 0, 16, 16] = 40.0  # a misaligned point; the truth is 10 m everywhere
    gt = torch.full_like(x["sparse"], 10.0)
    model = build_model("eventdc-tiny", head="residual", motion_fill=0)
    opt = torch.optim.Adam(model.parameters(), 1e-3)
    for _ in range(60):
        loss = ((model(x)["pred"] - gt) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():  # batch statistics, as in training: 60 steps do not settle the running ones
        out = model(x)
    assert (out["lidar_trust"][:, 0, 16, 16] < 0.5).all()
    assert (abs(out["pred"][:, 0, 16, 16] - 10.0) < 15.0).all()  # moved most of the way from 40 m



def test_misalignment_gate_drops_the_points_it_finds_misaligned():
    """At initialisation the gate keeps every point (the output equals the ungated model's); with a
    point's misalignment probability above the gate, the fill, the blend and the anchors lose it."""
    torch.manual_seed(0)
    x = _sample(b=1, h=32, w=32, density=0.0)
    x["sparse"][0, 0, 4, 4], x["sparse"][0, 0, 20, 20] = 5.0, 30.0
    plain = build_model("eventdc-tiny", motion_fill=0).eval()
    gated = build_model("eventdc-tiny", misalignment_gate=0.3, motion_fill=0).eval()
    shared = {k: v for k, v in plain.state_dict().items() if not k.startswith("residual_head.out.")}
    gated.load_state_dict(shared, strict=False)
    with torch.no_grad():
        out = gated.residual_head.out
        keep = [0, 1] + list(range(3, out.out_channels))  # the ungated head's channels
        out.weight[:, keep] = plain.residual_head.out.weight
        out.bias[keep] = plain.residual_head.out.bias
        torch.testing.assert_close(gated(x)["pred"], plain(x)["pred"])
        assert float(gated(x)["misalignment"].max()) == pytest.approx(float(torch.sigmoid(torch.tensor(-4.0))))
        out.bias[2] = 4.0  # every point now misaligned with probability 0.98 > 0.3
        res = gated(x)
    # No point is left: the image has no fill, and the output is softplus(0) everywhere, LiDAR pixels too.
    torch.testing.assert_close(res["pred"], torch.full_like(res["pred"], float(
        torch.nn.functional.softplus(torch.tensor(0.0))) * gated.config.depth_scale))
    assert float(res["lidar_trust"].max()) == 0.0


def test_misalignment_gate_is_checked():
    for bad in ({"misalignment_gate": 1.0}, {"misalignment_gate": -0.1}, {"misalignment_gate": 0.3, "head": "paper"},
                {"point_fallback": 4}, {"point_fallback": -1}, {"point_fallback": 5, "head": "paper"},
                {"motion_fill": 2}, {"motion_fill": -1}):
        with pytest.raises(EventDCError, match="misalignment_gate|point_fallback|motion_fill"):
            build_model("eventdc-tiny", **bad)
    # The paper's head does not use the motion fill; the CPU presets' head="paper" ablation turns the
    # deskew, the rays and the event time off (configs/cpu-bench/eventdc-tiny-paper-head.yaml).
    assert not hasattr(build_model("eventdc-tiny", head="paper", full_resolution_head=False, deskew_max_px=0,
                                   guide_rays=False, guide_event_time=False), "residual_head")


def test_closest_in_window_closed_form():
    from eventdc.models.propagation import closest_in_window

    sparse = torch.zeros(1, 1, 5, 7)
    sparse[0, 0, 2, 2], sparse[0, 0, 2, 3], sparse[0, 0, 0, 6] = 30.0, 10.0, 20.0
    closest = closest_in_window(sparse, 3)[0, 0].tolist()
    assert closest[2][2] == pytest.approx(10.0)  # the far point's window holds the near one
    assert closest[2][4] == pytest.approx(10.0) and closest[1][1] == pytest.approx(30.0)  # (1, 1): only 30 m
    assert closest[1][5] == pytest.approx(20.0) and closest[4][0] == 0.0  # no point in the window: 0
    torch.testing.assert_close(closest_in_window(sparse, 1), sparse)  # a 1x1 window is the input


def test_point_fallback_sends_a_distrusted_point_to_its_closest_neighbour():
    """With point_fallback a measured pixel's base depth is the closest point of its window: a distrusted
    far point next to a near one takes the near depth, where the default head returns the point itself."""
    torch.manual_seed(0)
    x = _sample(b=1, h=32, w=32, density=0.0)
    x["sparse"][0, 0, 10, 10], x["sparse"][0, 0, 10, 12] = 40.0, 8.0
    for k, expected in ((0, 40.0), (5, 8.0)):
        model = build_model("eventdc-tiny", point_fallback=k, propagation_steps=0, motion_fill=0).eval()
        with torch.no_grad():
            model.residual_head.out.bias[1] = -30.0  # distrust every point
            out = model(x)
        assert float(out["pred"][0, 0, 10, 10]) == pytest.approx(expected, rel=1e-4)
        assert float(out["pred"][0, 0, 10, 12]) == pytest.approx(8.0, rel=1e-4)  # the near point is its own closest


def test_motion_fill_takes_the_closest_point_where_the_head_sees_motion():
    """Where the moving-object probability is 1, a pixel's depth is the closest point of its 5x5 window
    and the LiDAR point is not kept (a background return on a moving object gives way to the object's
    point beside it); where it is 0, the head is the plain residual head. The probability starts near 0."""
    torch.manual_seed(0)
    x = _sample(b=1, h=32, w=32, density=0.0)
    x["sparse"][0, 0, 10, 10], x["sparse"][0, 0, 10, 12] = 40.0, 8.0
    model = build_model("eventdc-tiny", motion_fill=5, propagation_steps=0).eval()
    plain = build_model("eventdc-tiny", propagation_steps=0, motion_fill=0).eval()
    head = model.residual_head
    assert head.n_out == plain.residual_head.n_out + 1
    with torch.no_grad():
        start = model(x)
        assert float(start["moving"].max()) == pytest.approx(float(torch.sigmoid(torch.tensor(-3.0))))
        for bias, expected in ((-30.0, 40.0), (30.0, 8.0)):
            head.out.bias[head._moving_channel] = bias
            out = model(x)
            assert float(out["pred"][0, 0, 10, 10]) == pytest.approx(expected, rel=1e-4)
            assert float(out["pred"][0, 0, 10, 12]) == pytest.approx(8.0, rel=1e-4)  # its own closest point
        # With no motion anywhere the output is the plain head's (same weights elsewhere).
        head.out.bias[head._moving_channel] = -80.0
        state = {k: v for k, v in model.state_dict().items() if not k.startswith("residual_head.out.")}
        plain.load_state_dict(state, strict=False)
        torch.testing.assert_close(model(x)["pred"], plain(x)["pred"])


def test_motion_fill_over_several_windows_blends_their_closest_points_by_its_softmax():
    """motion_fill=(3, 9): where the head sees motion, a pixel's depth is the softmax mixture of the
    closest points of its 3x3 and 9x9 windows: one window's point when its logit dominates, the mean
    when the logits are equal (the initial state)."""
    torch.manual_seed(0)
    x = _sample(b=1, h=32, w=32, density=0.0)
    x["sparse"][0, 0, 10, 10], x["sparse"][0, 0, 10, 14] = 40.0, 8.0  # 4 px apart: in 9x9, not in 3x3
    model = build_model("eventdc-tiny", motion_fill=(3, 9), propagation_steps=0).eval()
    head = model.residual_head
    single = build_model("eventdc-tiny", motion_fill=3, propagation_steps=0).eval().residual_head
    assert head.n_out == single.n_out + 2
    k = head._moving_channel
    with torch.no_grad():
        head.out.bias[k] = 30.0  # moving everywhere
        for logits, expected in (((20.0, -20.0), 40.0), ((-20.0, 20.0), 8.0), ((0.0, 0.0), 24.0)):
            head.out.bias[k + 1], head.out.bias[k + 2] = logits
            out = model(x)
            assert float(out["pred"][0, 0, 10, 10]) == pytest.approx(expected, rel=1e-4)
            torch.testing.assert_close(out["motion_window_weights"].sum(1), torch.ones(1, 32, 32))
    for bad in ((3, 4), (0, 3), ()):
        with pytest.raises(EventDCError, match="motion_fill"):
            build_model("eventdc-tiny", motion_fill=bad)
    assert build_model("eventdc-tiny", motion_fill=[3, 9]).config.motion_fill == (3, 9)  # a YAML list


def test_move_points_closed_form_the_closest_wins_a_shared_pixel():
    from eventdc.models.propagation import move_points

    sparse = torch.zeros(1, 1, 4, 5)
    sparse[0, 0, 1, 1], sparse[0, 0, 2, 3], sparse[0, 0, 1, 3], sparse[0, 0, 3, 4] = 5.0, 7.0, 9.0, 2.0
    disp = torch.zeros(1, 2, 4, 5)
    disp[0, 0, 1, 1] = 2.4   # (1, 1) -> (1, 3), rounded
    disp[0, 1, 2, 3] = -1.0  # (2, 3) -> (1, 3)
    disp[0, 0, 3, 4] = 30.0  # clamped to the image: stays at column 4
    disp[0, 1, 0, 0] = 3.0   # no point there: nothing moves
    expected = torch.zeros(1, 1, 4, 5)
    expected[0, 0, 1, 3], expected[0, 0, 3, 4] = 5.0, 2.0  # 5 beats 9 and 7 on (1, 3)
    torch.testing.assert_close(move_points(sparse, disp), expected)


def test_deskew_starts_as_the_identity_and_moves_points_by_velocity_times_their_instant():
    torch.manual_seed(0)
    x = _sample(b=1, h=32, w=32, density=0.0)
    x["sparse"][0, 0, 10, 10] = 20.0
    x["sparse_time"] = torch.zeros(1, 1, 32, 32)
    x["sparse_time"][0, 0, 10, 10] = -0.02  # captured 20 ms before the image
    model = build_model("eventdc-tiny", deskew_max_px=8, propagation_steps=0, motion_fill=0, lidar_trust=False).eval()
    plain = build_model("eventdc-tiny", propagation_steps=0, motion_fill=0, lidar_trust=False, deskew_max_px=0).eval()
    head = model.residual_head
    assert head.n_out == plain.residual_head.n_out + 2
    state = {k: v for k, v in model.state_dict().items() if not k.startswith("residual_head.out.")}
    plain.load_state_dict(state, strict=False)
    with torch.no_grad():
        out = model(x)
        assert float(out["lidar_displacement"].abs().max()) == 0.0
        torch.testing.assert_close(out["pred"], plain(x)["pred"])
        # 1.5 px per 10 ms to the right for 20 ms: the point lands 3 px right (tanh bound: 8 tanh(3/8) = 2.87).
        head.out.bias[head._velocity_channel] = 1.5
        out = model(x)
        moved = 8 * torch.tanh(torch.tensor(3.0 / 8))
        assert float(out["lidar_displacement"][0, 0, 10, 10]) == pytest.approx(float(moved), rel=1e-5)
        assert float(out["lidar_displacement"][0, 0, 0, 0]) == 0.0  # only where there is a point
        assert float(out["pred"][0, 0, 10, 13]) == pytest.approx(20.0, rel=1e-4)  # the point kept, moved


def test_velocity_branch_predicts_the_deskew_apart_from_the_shared_output():
    x = _sample(b=1, h=32, w=32, density=0.0)
    x["sparse"][0, 0, 10, 10] = 20.0
    x["sparse_time"] = torch.zeros(1, 1, 32, 32)
    x["sparse_time"][0, 0, 10, 10] = -0.02
    options = dict(deskew_max_px=8, propagation_steps=0, motion_fill=0, lidar_trust=False)
    shared = build_model("eventdc-tiny", **options).eval()
    model = build_model("eventdc-tiny", velocity_branch=True, **options).eval()
    head = model.residual_head
    assert head.n_out == shared.residual_head.n_out - 2  # the velocity's two channels left the shared layer
    with torch.no_grad():
        assert float(model(x)["lidar_displacement"].abs().max()) == 0.0  # the identity at initialisation
        head.out.bias.fill_(1.5)  # the shared layer no longer moves the points...
        assert float(model(x)["lidar_displacement"].abs().max()) == 0.0
        head.out.bias.zero_()
        head.velocity_out.bias[0] = 1.5  # ...the branch does: 1.5 px per 10 ms right for 20 ms, bounded by 8 tanh
        out = model(x)
    assert float(out["lidar_displacement"][0, 0, 10, 10]) == pytest.approx(8 * math.tanh(3 / 8), rel=1e-5)
    assert float(out["pred"][0, 0, 10, 13]) == pytest.approx(20.0, rel=1e-4)
    with pytest.raises(EventDCError, match="velocity_branch"):
        build_model("eventdc-tiny", deskew_max_px=0, velocity_branch=True)


def test_deskew_without_the_points_instants_leaves_them_where_measured():
    model = build_model("eventdc-tiny", deskew_max_px=8).eval()
    x = _sample(b=1, h=32, w=32)
    with torch.no_grad():
        for p in model.residual_head.out.parameters():  # a head that moves the points
            p.normal_(0, 0.5)
        at_zero = model(dict(x, sparse_time=torch.zeros_like(x["sparse_time"])))
        assert float(model(x)["lidar_displacement"].abs().max()) > 0  # the instants given: the points move
        del x["sparse_time"]
        with pytest.warns(UserWarning, match="sparse_time.*point_times"):
            without = model(x)  # a recording without a sweep model: every point as if at the image instant
    assert float(at_zero["lidar_displacement"].abs().max()) == 0.0
    torch.testing.assert_close(without["pred"], at_zero["pred"])
    with pytest.raises(EventDCError, match="deskew_max_px"):
        build_model("eventdc-tiny", deskew_max_px=-1)


def test_guide_rays_are_the_viewing_rays_of_K_and_need_it():
    from eventdc.models.eventdc import pixel_rays

    K = torch.tensor([[[100.0, 0, 10.0], [0, 50.0, 4.0], [0, 0, 1]]])
    rays = pixel_rays(K, 8, 20)
    assert rays.shape == (1, 2, 8, 20)
    assert float(rays[0, 0, 3, 15]) == pytest.approx((15 - 10) / 100) and float(rays[0, 1, 6, 0]) == pytest.approx((6 - 4) / 50)
    model = build_model("eventdc-tiny", guide_rays=True).eval()
    x = _sample(b=1, h=32, w=32)
    del x["K"]
    with pytest.raises(EventDCError, match="'K'"):
        model(x)
    with torch.no_grad():
        assert model(dict(x, K=K))["pred"].shape == (1, 1, 32, 32)


def test_mean_fill_is_the_residual_heads_start_and_exports_to_onnx(tmp_path):
    model = build_model("eventdc-tiny", fill="mean").eval()
    x = _sample(b=1, h=32, w=32)
    with torch.no_grad():
        out = model(x)
    # At initialisation the correction is 0 and the deskew still: every empty pixel starts at the fill.
    fill, _ = depth_fill(x["sparse"] / model.config.depth_scale, "mean")
    empty = x["sparse"] == 0
    torch.testing.assert_close(out["initial"][empty], (fill * model.config.depth_scale)[empty])
    assert not torch.allclose(fill, closest_depth_fill(x["sparse"] / model.config.depth_scale)[0])
    with pytest.raises(EventDCError, match="unknown fill 'median'"):
        build_model("eventdc-tiny", fill="median")
    with pytest.raises(EventDCError, match="needs head='residual'"):
        build_model("eventdc-quarter", fill="mean")

    onnxruntime = pytest.importorskip("onnxruntime")

    class MeanFill(torch.nn.Module):
        def forward(self, sparse):
            return depth_fill(sparse, "mean")[0]

    path = tmp_path / "fill.onnx"
    torch.onnx.export(MeanFill(), (x["sparse"],), str(path), input_names=["sparse"], opset_version=17, dynamo=False)
    (exported,) = onnxruntime.InferenceSession(str(path), providers=["CPUExecutionProvider"]).run(
        None, {"sparse": x["sparse"].numpy()})
    torch.testing.assert_close(torch.from_numpy(exported), MeanFill()(x["sparse"]), rtol=1e-5, atol=1e-5)


def test_fill_level_is_the_first_pyramid_level_with_a_point():
    from eventdc.models.propagation import fill_level

    sparse = torch.zeros(1, 1, 8, 8)
    sparse[0, 0, 1, 1] = 5.0
    level = fill_level(sparse, levels=3)
    assert level[0, 0, 1, 1] == 0  # the point
    assert level[0, 0, 0, 0] == 1 and level[0, 0, 1, 0] == 1  # its 2x2 cell
    assert level[0, 0, 3, 3] == 2 and level[0, 0, 0, 2] == 2  # its 4x4 cell
    assert level[0, 0, 7, 7] == 3 and level[0, 0, 4, 0] == 3  # the 8x8 top cell
    assert (fill_level(torch.zeros(1, 1, 8, 8), levels=3) == 4).all()  # no point at all: levels + 1
    model = build_model("eventdc-tiny", guide_fill_level=True).eval()
    assert model.guide.conv[0].in_channels == build_model("eventdc-tiny").guide.conv[0].in_channels + 1
    with torch.no_grad():
        assert model(_sample(b=1, h=32, w=32))["pred"].shape == (1, 1, 32, 32)


def test_residual_blocks_deepen_the_head_and_start_as_without():
    """``residual_blocks`` adds basic blocks at H/2; the head's output conv starts at zero, so at
    initialisation the prediction is the one-conv head's: the fill with the LiDAR kept."""
    torch.manual_seed(0)
    deeper = build_model("eventdc-tiny", residual_blocks=2).eval()
    plain = build_model("eventdc-tiny").eval()
    blocks = [m for m in deeper.residual_head.body if m.__class__.__name__ == "BasicBlock"]
    assert len(blocks) == 2 and len(plain.residual_head.body) == 2
    # Everything the plain model has loads into the deeper one under the same names (old checkpoints).
    missing, unexpected = deeper.load_state_dict(plain.state_dict(), strict=False)
    assert not unexpected and missing and all(k.startswith("residual_head.body.") for k in missing)
    sample = _sample(b=1, h=32, w=32)
    with torch.no_grad():
        torch.testing.assert_close(deeper(sample)["pred"], plain(sample)["pred"])
        # Once the output conv has learned something, the blocks change what reaches it.
        weight = torch.randn_like(plain.residual_head.out.weight) * 0.1
        for model in (deeper, plain):
            model.residual_head.out.weight.copy_(weight)
        assert (deeper(sample)["pred"] - plain(sample)["pred"]).abs().max() > 1e-3
    with pytest.raises(EventDCError, match="residual_blocks"):
        build_model("eventdc-tiny", residual_blocks=-1)
    with pytest.raises(EventDCError, match="residual_blocks"):
        build_model("eventdc-quarter", residual_blocks=1)  # the paper's head has no such body


def test_integration_with_pixel_weights_closed_form():
    """With the exact gradients of a depth T, T is the minimiser for any anchor weights when the anchor
    is T; with weight 0 only the gradients count (T up to the initial's offset); and each image's solve
    is its own (a batch of two equals each alone)."""
    from eventdc.models.propagation import image_gradient, integrate_gradients

    torch.manual_seed(11)
    target = torch.randn(2, 1, 10, 12, dtype=torch.float64).cumsum(-1).cumsum(-2) * 0.1 + 5
    gx, gy = image_gradient(target)
    weight = torch.rand_like(target) * (torch.rand_like(target) < 0.3)
    got = integrate_gradients(gx, gy, target, weight, torch.zeros_like(target), steps=300)
    torch.testing.assert_close(got, target, rtol=0, atol=1e-6)
    # No anchor at all: the gradients fix D up to a constant, which stays the initial's mean offset (CG on
    # the Laplacian never changes the mean). The start is off by 3 m plus a zero-mean disturbance.
    disturbance = torch.randn_like(target)
    disturbance -= disturbance.mean((2, 3), keepdim=True)
    free = integrate_gradients(gx, gy, target, torch.zeros_like(target), target + 3.0 + disturbance, steps=300)
    torch.testing.assert_close(free, target + 3.0, rtol=0, atol=1e-6)
    one = integrate_gradients(gx[:1], gy[:1], target[:1], weight[:1], torch.zeros_like(target[:1]), steps=7)
    both = integrate_gradients(gx, gy, target, weight, torch.zeros_like(target), steps=7)
    torch.testing.assert_close(both[:1], one)


def _share_plain_weights(model, plain) -> None:
    """Give ``model`` (eventdc-tiny with the depth integration) ``plain``'s weights wherever the two share
    them: the head's output conv differs only by the integration's three channels, which keep theirs."""
    head = model.residual_head
    k = head._integration_channel
    state = plain.state_dict()
    for name in ("residual_head.out.weight", "residual_head.out.bias"):
        mine = model.state_dict()[name].clone()
        keep = [i for i in range(head.n_out) if not k <= i < k + 3]
        if name.endswith("weight"):
            mine[:, keep] = state[name]
        else:
            mine[keep] = state[name]
        state = {**state, name: mine}
    model.load_state_dict(state)


def test_depth_integration_in_the_head_starts_as_a_mild_smoothing():
    torch.manual_seed(0)
    model = build_model("eventdc-tiny", integration_steps=10).eval()
    plain = build_model("eventdc-tiny").eval()
    head = model.residual_head
    assert head.n_out == plain.residual_head.n_out + 3
    k = head._integration_channel
    assert head.out.bias[k] == 0 and head.out.bias[k + 1] == 0 and head.out.bias[k + 2] == 3.0
    _share_plain_weights(model, plain)  # the only difference is the integration
    # LiDAR on a smooth surface (a ramp from 5 to 20 m), as real scenes mostly are.
    sample = _sample(b=1, h=32, w=32)
    ramp = torch.linspace(5.0, 20.0, 32).view(1, 1, 32, 1).expand(1, 1, 32, 32)
    sample["sparse"] = ramp * (sample["sparse"] > 0)
    with torch.no_grad():
        smooth, sharp = model(sample)["pred"], plain(sample)["pred"]
    change = ((smooth - sharp).abs().mean() / sharp.abs().mean()).item()
    assert 0 < change < 0.02
    with pytest.raises(EventDCError, match="integration_steps"):
        build_model("eventdc-tiny", integration_steps=-1)


def test_residual_depth_integration_starts_as_the_identity():
    """With the gradients predicted as a correction of the propagated depth's own, the integration at
    initialisation returns the propagated depth exactly, depth edges included (round 10's absolute
    gradients start at 0 and smooth them); trained gradients then move it."""
    torch.manual_seed(0)
    model = build_model("eventdc-tiny", integration_steps=10, integration_residual=True).eval()
    plain = build_model("eventdc-tiny").eval()
    head = model.residual_head
    k = head._integration_channel
    _share_plain_weights(model, plain)
    sample = _sample(b=2, h=32, w=32)
    # A depth edge: a pole at 8 m in front of a wall at 60 m.
    edge = torch.full((2, 1, 32, 32), 60.0)
    edge[..., 10:14] = 8.0
    sample["sparse"] = edge * (sample["sparse"] > 0)
    with torch.no_grad():
        torch.testing.assert_close(model(sample)["pred"], plain(sample)["pred"], rtol=1e-5, atol=1e-4)
        head.out.weight[k:k + 2].normal_(0, 0.3)
        assert (model(sample)["pred"] - plain(sample)["pred"]).abs().max() > 1e-2
    with pytest.raises(EventDCError, match="integration_residual"):
        build_model("eventdc-tiny", integration_residual=True)

def test_velocity_pooling_spreads_a_confident_velocity_over_its_window():
    """Closed form: one confident pixel's velocity becomes the pooled velocity of every pixel whose k×k
    window holds it; the blend weighs it against each pixel's own, and the option only exists with a deskew."""
    from eventdc.models.heads import pool_velocity

    velocity = torch.zeros(1, 2, 12, 12)
    velocity[0, :, 4, 4] = torch.tensor([3.0, -1.0])
    velocity[0, 0, 11, 11] = 7.0  # outside the confident pixel's window, and the only confidence in its own
    confidence = torch.full((1, 1, 12, 12), -30.0)
    confidence[0, 0, 4, 4] = 30.0
    confidence[0, 0, 11, 11] = 0.0
    pooled = pool_velocity(velocity, confidence, torch.full((1, 1, 12, 12), 30.0), 5)  # blend 1: the pooled one
    window = torch.zeros(12, 12, dtype=torch.bool)
    window[2:7, 2:7] = True
    torch.testing.assert_close(pooled[0, 0][window], torch.full((25,), 3.0))
    torch.testing.assert_close(pooled[0, 1][window], torch.full((25,), -1.0))
    assert float(pooled[0, 0, 11, 11]) == pytest.approx(7.0, rel=1e-4)  # alone in its window: its own
    own = pool_velocity(velocity, confidence, torch.full((1, 1, 12, 12), -30.0), 5)  # blend 0: the identity
    torch.testing.assert_close(own, velocity)
    half = pool_velocity(velocity, confidence, torch.zeros(1, 1, 12, 12), 5)
    torch.testing.assert_close(half, (velocity + pooled) / 2)
    model = build_model("eventdc-tiny", velocity_pooling=15)
    assert model.residual_head.n_out == build_model("eventdc-tiny").residual_head.n_out + 2
    for bad in ({"velocity_pooling": 4}, {"velocity_pooling": -1}, {"velocity_pooling": 5, "deskew_max_px": 0}):
        with pytest.raises(EventDCError, match="velocity_pooling"):
            build_model("eventdc-tiny", **bad)
