"""Baselines: registry contract, forward/backward of every learned one, and one closed-form or
behavioural check per method (CSPN/NLSPN/DySPN propagation, FusionNet fusion, IP-Basic, linear
interpolation, OGNI-DC integration, RigNet guidance, LP-Net filters); SigNet's own checks are in
test_signet.py."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
import torch.nn.functional as F

import trainkit
from eventdc.runtime.batch import synthetic_batch
from eventdc.cli import main
from eventdc.datasets import EventDCDataset
from eventdc.errors import EventDCError
from eventdc.losses import build_loss
from eventdc.metrics import MetricAccumulator
from eventdc.models import build_model, list_models
from eventdc.models.baselines import cspn, dyspn, interpolation, ipbasic, lpnet, nlspn, ognidc, rignet
from eventdc.models.propagation import gradient_adjoint, image_gradient

LEARNED = ["s2d", "cspn", "nlspn", "dyspn", "fusionnet", "rignet", "ognidc", "lpnet", "signet"]
NON_LEARNED = ["nearest", "linear", "ipbasic", "ipbasic-extrapolate"]


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    # Inputs here are tiny: extra threads only add synchronisation cost on a shared 2-core machine.
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _batch(width=32, height=32, batch=2, seed=0):
    b = synthetic_batch(width, height, batch=batch, seed=seed)
    b["gt"] = torch.rand(batch, 1, height, width, generator=torch.Generator().manual_seed(seed)) * 20 + 1
    return b


def _n_params(model):
    return sum(p.numel() for p in model.parameters())


# -- registry and contract ----------------------------------------------------------------------
def test_every_method_has_a_paper_and_a_cpu_size_and_cpu_matches_eventdc_tiny():
    names = list_models()
    tiny = _n_params(build_model("eventdc-tiny"))
    for name in LEARNED:
        assert name in names and f"{name}-cpu" in names
        cpu = _n_params(build_model(f"{name}-cpu"))
        assert 0.85 * tiny <= cpu <= 1.15 * tiny, (name, cpu, tiny)
    for name in NON_LEARNED:
        assert name in names and _n_params(build_model(name)) == 0


def test_width_override_and_bad_options():
    small = _n_params(build_model("s2d-cpu", width=0.125))
    assert small < 0.5 * _n_params(build_model("s2d-cpu"))
    with pytest.raises(EventDCError, match="no_such_option"):
        build_model("nlspn-cpu", no_such_option=1)
    with pytest.raises(EventDCError, match="width must be positive"):
        build_model("cspn-cpu", width=0)
    with pytest.raises(EventDCError, match="blur"):
        build_model("ipbasic", blur="box")


@pytest.mark.parametrize("name", LEARNED)
def test_forward_backward_and_batch_independence(name):
    torch.manual_seed(0)
    model = build_model(f"{name}-cpu")
    batch = _batch()
    out = model(batch)
    assert out["pred"].shape == (2, 1, 32, 32) and torch.isfinite(out["pred"]).all()
    total, terms = build_loss({"w_re": 1, "w_str": 1, "w_mot": 0.1})(out, batch)
    total.backward()
    grads = [p.grad for p in model.parameters() if p.requires_grad]
    # Every parameter takes part in the prediction.
    assert all(g is not None for g in grads), [n for n, p in model.named_parameters() if p.grad is None]
    assert sum(float(g.abs().sum()) for g in grads) > 0
    # Eval mode: each image's prediction does not depend on the rest of the batch.
    model.eval()
    with torch.no_grad():
        both = model(batch)["pred"]
        first = model({k: v[:1] for k, v in batch.items()})["pred"]
    assert (both >= 0).all()
    torch.testing.assert_close(both[:1], first, rtol=1e-4, atol=1e-4)


@pytest.mark.parametrize("name", ["s2d-cpu", "nlspn-cpu", "fusionnet-cpu", "rignet-cpu"])
def test_bad_input_is_refused_with_a_clear_error(name):
    model = build_model(name).eval()
    batch = _batch()
    with pytest.raises(EventDCError, match="multiples of"):
        model({k: v[..., :30, :30] for k, v in batch.items()})
    with pytest.raises(EventDCError, match="'sparse'"):
        model({"rgb": batch["rgb"]})
    with pytest.raises(EventDCError, match="'sparse' has shape"):
        model({"rgb": batch["rgb"], "sparse": batch["sparse"][:, :, :16]})


def test_s2d_fits_one_sample():
    torch.manual_seed(0)
    model = build_model("s2d-cpu", norm="group")
    batch = _batch(16, 16, batch=1)
    opt = torch.optim.Adam(model.parameters(), 3e-3)
    losses = []
    for _ in range(30):
        loss = F.l1_loss(model(batch)["pred"], batch["gt"])
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert losses[-1] < 0.5 * losses[0], losses


# -- CSPN ---------------------------------------------------------------------------------------
def _explicit_cspn_step(h, h0, kappa):
    """One CSPN step by direct indexing (paper eq. 1), kappa B×8×H×W normalised, zero padding."""
    b, _, H, W = h.shape
    offsets = [(dy, dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1) if (dy, dx) != (0, 0)]
    centre = 1 - kappa.sum(1, keepdim=True)
    out = centre * h0
    padded = F.pad(h, (1, 1, 1, 1))
    for k, (dy, dx) in enumerate(offsets):
        out = out + kappa[:, k:k + 1] * padded[..., 1 + dy:1 + dy + H, 1 + dx:1 + dx + W]
    return out


def test_cspn_zero_affinity_leaves_the_input_unchanged():
    init = torch.rand(2, 1, 8, 9) * 10
    zero = torch.zeros(2, 8, 8, 9)
    torch.testing.assert_close(cspn.cspn_propagate(init, zero, 24), init)
    sparse = torch.zeros_like(init)
    sparse[:, :, 3, 4] = 42.0
    out = cspn.cspn_propagate(init, zero, 24, sparse)
    expected = init.clone()
    expected[:, :, 3, 4] = 42.0
    torch.testing.assert_close(out, expected)


def test_cspn_step_matches_the_paper_equation_and_normalises():
    torch.manual_seed(1)
    init, raw = torch.rand(1, 1, 6, 7), torch.randn(1, 8, 6, 7)
    kappa, centre = cspn.normalise_affinity(raw)
    torch.testing.assert_close(kappa.abs().sum(1), torch.ones(1, 6, 7))
    torch.testing.assert_close(centre + kappa.sum(1, keepdim=True), torch.ones(1, 1, 6, 7))
    h = init
    for _ in range(3):
        h = _explicit_cspn_step(h, init, kappa)
    torch.testing.assert_close(cspn.cspn_propagate(init, raw, 3), h)


# -- NLSPN --------------------------------------------------------------------------------------
def test_nlspn_with_zero_offsets_is_a_3x3_propagation():
    torch.manual_seed(2)
    init = torch.rand(1, 1, 6, 7)
    aff = nlspn.normalise_affinity(torch.randn(1, 8, 6, 7), torch.tensor([2.0]), None)
    assert float(aff.abs().sum(1).max()) <= 1 + 1e-6
    offsets = nlspn.centre_offsets(torch.zeros(1, 16, 6, 7))
    weights = nlspn.centre_weights(aff)
    got = nlspn.nlspn_propagate(init, offsets, weights, 2)
    h = init
    for _ in range(2):  # NLSPN's centre term uses h_t, CSPN's uses h_0: compare with h as both
        h = _explicit_cspn_step(h, h, aff)
    torch.testing.assert_close(got, h, rtol=1e-5, atol=1e-6)


def test_nlspn_integer_offsets_sample_the_shifted_neighbour():
    x = torch.arange(30.0).view(1, 1, 5, 6)
    neighbour = torch.zeros(1, 16, 5, 6)
    neighbour[:, 1] = 1.0  # tap 0 (top-left, dy=dx=-1) moved one pixel right: now straight up
    sampled = nlspn.sample_at(x, nlspn.centre_offsets(neighbour))
    torch.testing.assert_close(sampled[0, 0, 1:, :], x[0, 0, :-1, :])
    torch.testing.assert_close(sampled[0, 4], x[0, 0])


def test_nlspn_backends_agree():
    torch.manual_seed(12)
    model = build_model("nlspn-cpu").eval()
    with torch.no_grad():
        model.guide_head.bias[:16].uniform_(-2, 2)  # non-trivial offsets
        batch = _batch(batch=1)
        ours = model(batch)["pred"]
        model.dcn_backend = "torchvision"
        torch.testing.assert_close(model(batch)["pred"], ours, rtol=1e-4, atol=1e-4)


def test_nlspn_preserves_the_sparse_points():
    torch.manual_seed(3)
    batch = _batch()
    model = build_model("nlspn-cpu").eval()
    with torch.no_grad():
        pred = model(batch)["pred"]
    valid = batch["sparse"] > 0
    torch.testing.assert_close(pred[valid], batch["sparse"][valid], rtol=1e-5, atol=1e-5)
    model = build_model("nlspn-cpu", preserve_input=False).eval()
    with torch.no_grad():
        assert not torch.allclose(model(batch)["pred"][valid], batch["sparse"][valid], atol=1e-2)


# -- DySPN --------------------------------------------------------------------------------------
def test_dyspn_rings_and_zero_attention():
    ring = dyspn.ring_index()
    assert [(ring == r).sum().item() for r in (1, 2, 3)] == [8, 16, 24]
    init = torch.rand(1, 1, 9, 10)
    affinity = torch.rand(1, 48, 9, 10)
    affinity = affinity / affinity.sum(1, keepdim=True)
    torch.testing.assert_close(dyspn.dyspn_propagate(init, affinity, torch.zeros(1, 6, 3, 9, 10)), init)


def test_dyspn_step_matches_direct_indexing():
    torch.manual_seed(4)
    H, W = 9, 10
    init, affinity = torch.rand(1, 1, H, W), torch.rand(1, 48, H, W) / 48
    attention = torch.rand(1, 2, 3, H, W)
    offsets = [(dy, dx) for dy in range(-3, 4) for dx in range(-3, 4) if (dy, dx) != (0, 0)]
    padded_index = lambda h, dy, dx: F.pad(h, (3, 3, 3, 3))[..., 3 + dy:3 + dy + H, 3 + dx:3 + dx + W]  # noqa: E731
    h = init
    for t in range(2):
        acc, total = torch.zeros_like(h), torch.zeros_like(h)
        for k, (dy, dx) in enumerate(offsets):
            w = attention[:, t, max(abs(dy), abs(dx)) - 1][:, None] * affinity[:, k:k + 1]
            acc, total = acc + w * padded_index(h, dy, dx), total + w
        h = (1 - total) * init + acc
    torch.testing.assert_close(dyspn.dyspn_propagate(init, affinity, attention), h)


# -- FusionNet ----------------------------------------------------------------------------------
def test_fusionnet_prediction_is_the_confidence_weighted_mix():
    torch.manual_seed(5)
    model = build_model("fusionnet-cpu").eval()
    with torch.no_grad():
        out = model(_batch())
    g, l, wg, wl = out["global_pred"], out["local_pred"], out["global_confidence"], out["local_confidence"]
    torch.testing.assert_close(wg + wl, torch.ones_like(wg))
    torch.testing.assert_close(out["pred"], (wg * g + wl * l).clamp_min(0))
    assert (out["pred"] >= torch.minimum(g, l).clamp_min(0) - 1e-5).all()
    assert (out["pred"] <= torch.maximum(g, l).clamp_min(0) + 1e-5).all()


# -- IP-Basic -----------------------------------------------------------------------------------
def _scanlines(H=40, W=48, near=5.0, far=20.0, edge=20, spacing=4, first=8):
    """LiDAR-like rows every ``spacing`` px from row ``first``: near on the left, far on the right."""
    depth = np.where(np.arange(W)[None, :] < edge, near, far) * np.ones((H, 1))
    sparse = np.zeros((H, W), np.float32)
    sparse[first::spacing] = depth[first::spacing]
    return sparse


def test_ip_basic_fills_scanlines_and_near_wins_at_the_edge():
    sparse = _scanlines()
    out = ipbasic.ip_basic_fill(sparse)
    rows = slice(8, 37)  # between the first and the last scanline
    region = np.round(out[rows], 4)  # the bilateral filter works in float32: 1e-5 m of noise
    assert np.isin(region, [5.0, 20.0]).all()  # a two-level scene stays two-level
    assert (region[:, :20] == 5.0).all()
    assert (region[:, 30:] == 20.0).all()
    # Dilation in inverted depth: the near surface grows over the far one, never the reverse.
    assert (region[:, 20] == 5.0).all() and (region[1:-1, 21] == 5.0).all()
    assert (out[:3] == 0).all()  # no extrapolation to the top by default (5 px of dilation reach)


def test_ip_basic_extrapolate_fills_to_the_top_and_constant_stays_constant():
    sparse = np.zeros((40, 48), np.float32)
    sparse[10::3, ::2] = 7.5
    out = ipbasic.ip_basic_fill(sparse, extrapolate=True)
    np.testing.assert_allclose(out[:37], 7.5, atol=1e-4)
    model = build_model("ipbasic-extrapolate")
    pred = model({"sparse": torch.from_numpy(sparse)[None, None]})["pred"]
    np.testing.assert_array_equal(pred[0, 0].numpy(), out)


# -- linear interpolation -----------------------------------------------------------------------
def test_linear_interpolation_is_exact_on_a_plane():
    rng = np.random.default_rng(0)
    H, W = 40, 56
    yy, xx = np.mgrid[:H, :W]
    plane = (4.0 + 0.05 * xx + 0.11 * yy).astype(np.float32)
    keep = rng.random((H, W)) < 0.04
    keep[[0, 0, -1, -1], [0, -1, 0, -1]] = True  # the hull covers the image
    out = interpolation.linear_fill(np.where(keep, plane, 0))
    np.testing.assert_allclose(out, plane, atol=1e-4)


def test_linear_interpolation_outside_the_hull_is_nearest():
    sparse = np.zeros((20, 20), np.float32)
    sparse[5, 5], sparse[5, 10], sparse[10, 5] = 1.0, 2.0, 3.0
    out = interpolation.linear_fill(sparse)
    assert out[6, 6] == pytest.approx(1.0 + 0.2 * 1 + 0.4 * 1)  # the plane 1 + 0.2 dx + 0.4 dy
    assert out[19, 0] == 3.0 and out[0, 19] == 2.0
    with pytest.raises(EventDCError, match="no valid point"):
        interpolation.linear_fill(np.zeros((4, 4)))


def test_non_learned_methods_evaluate_by_name(tmp_path_factory, tmp_path):
    base = tmp_path_factory.getbasetemp()
    data = trainkit.toy_dataset(base / "trainkit_toy")
    for name, fill in [("linear", interpolation.linear_fill), ("ipbasic", ipbasic.ip_basic_fill)]:
        out = tmp_path / f"{name}.json"
        assert main(["eval", "--data", str(data), "--split", "val", "--model", name, "--json", str(out)]) == 0
        acc = MetricAccumulator()
        for sample in EventDCDataset(data, "val"):
            pred = np.round(fill(sample["sparse"][0].numpy()) * 256) / 256  # the PNG grid
            acc.add(pred, sample["gt"][0].numpy(), sample["motion"][0].numpy())
        got = json.loads(out.read_text())
        assert got["all"]["rmse_mm"] == pytest.approx(acc.result()["all"]["rmse_mm"], rel=1e-9)


def test_a_baseline_trains_and_evaluates_from_its_checkpoint(tmp_path_factory, tmp_path):
    base = tmp_path_factory.getbasetemp()
    ckpt = trainkit.tiny_checkpoint(base, model="cspn-cpu")
    data = base / "trainkit_toy"
    out = tmp_path / "eval.json"
    assert main(["eval", "--data", str(data), "--split", "val", "--checkpoint", str(ckpt), "--json", str(out)]) == 0
    assert np.isfinite(json.loads(out.read_text())["all"]["rmse_mm"])


# -- OGNI-DC ------------------------------------------------------------------------------------
def test_ognidc_gradient_adjoint_is_exact():
    torch.manual_seed(6)
    d, gx, gy = torch.randn(2, 1, 7, 9), torch.randn(2, 1, 7, 9), torch.randn(2, 1, 7, 9)
    dx, dy = image_gradient(d)
    lhs = (dx * gx).sum() + (dy * gy).sum()
    assert float(lhs) == pytest.approx(float((d * gradient_adjoint(gx, gy)).sum()), abs=1e-4)


def test_ognidc_integration_recovers_depth_from_its_exact_gradients():
    torch.manual_seed(7)
    depth = (torch.randn(2, 1, 12, 14, dtype=torch.float64).cumsum(-1).cumsum(-2) * 0.1 + 10)
    sparse = depth * (torch.rand_like(depth) < 0.05)
    sparse[:, :, 3, 3] = depth[:, :, 3, 3]  # at least one anchor per image
    gx, gy = image_gradient(depth)
    got = ognidc.integrate_depth(gx, gy, sparse, torch.zeros_like(depth), steps=400)
    torch.testing.assert_close(got, depth, rtol=0, atol=1e-6)
    # Few steps from a warm start already close the gap, and the solve is differentiable.
    gx.requires_grad_(True)
    few = ognidc.integrate_depth(gx, gy, sparse, depth + 0.01 * torch.randn_like(depth), steps=5)
    few.sum().backward()
    assert gx.grad is not None and torch.isfinite(gx.grad).all()


def test_ognidc_iterations_are_reported():
    model = build_model("ognidc-cpu", iterations=3).eval()
    with torch.no_grad():
        out = model(_batch(batch=1))
    assert len(out["iteration_preds"]) == 3 and out["gradients"].shape == (1, 2, 32, 32)


# -- RigNet -------------------------------------------------------------------------------------
def test_rignet_spatially_variant_conv_with_a_constant_kernel_is_a_depthwise_conv():
    torch.manual_seed(8)
    x, k = torch.randn(2, 5, 8, 9), torch.randn(9)
    got = rignet.spatially_variant_conv(x, k.view(1, 9, 1, 1).expand(2, 9, 8, 9))
    want = F.conv2d(x, k.view(1, 1, 3, 3).expand(5, 1, 3, 3), padding=1, groups=5)
    torch.testing.assert_close(got, want, rtol=1e-5, atol=1e-5)


def test_rignet_depends_on_the_image():
    torch.manual_seed(9)
    model = build_model("rignet-cpu").eval()
    batch = _batch(batch=1)
    other = dict(batch, rgb=batch["rgb"].flip(-1))
    with torch.no_grad():
        assert not torch.allclose(model(batch)["pred"], model(other)["pred"])


# -- LP-Net -------------------------------------------------------------------------------------
def test_lpnet_filters_keep_constant_depth_and_the_pyramid_doubles():
    torch.manual_seed(10)
    sdf = lpnet.SelectiveDepthFilter(6)
    d = torch.full((1, 1, 8, 8), 3.25)
    torch.testing.assert_close(sdf(d, torch.randn(1, 6, 8, 8)), d)
    one_hot = torch.full((1, 9, 8, 8), -30.0)
    one_hot[:, 4] = 30.0
    x = torch.randn(1, 1, 8, 8)
    torch.testing.assert_close(lpnet.local_filter(x, one_hot), x)
    model = build_model("lpnet-cpu").eval()
    with torch.no_grad():
        pyramid = model(_batch(batch=1))["pyramid"]
    assert [p.shape[-1] for p in pyramid] == [2, 4, 8, 16, 32]


# -- deployment ---------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["nlspn-cpu", "ognidc-cpu"])
def test_learned_baseline_exports_to_onnx_and_matches_torch(name, tmp_path):
    from eventdc.runtime.onnx import model_to_onnx, ort_feeds, ort_session

    torch.manual_seed(11)
    model = build_model(name).eval()
    batch = {k: v for k, v in _batch(batch=1).items() if k in ("rgb", "sparse", "K")}
    with torch.no_grad():
        want = model(batch)["pred"].numpy()
    model_to_onnx(model, batch, tmp_path / "m.onnx")
    session = ort_session(tmp_path / "m.onnx", threads=1)
    got = session.run(None, ort_feeds(session, batch))[0]
    np.testing.assert_allclose(got, want, rtol=1e-3, atol=1e-3)


def test_benchmark_script_replaces_only_its_table():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "baselines.py"
    spec = importlib.util.spec_from_file_location("baselines_bench", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    rows = [{"model": "eventdc-tiny", "params": 1e6, "macs": 2e9, "latency_ms": 10.0},
            {"model": "s2d-cpu", "params": 2e6, "macs": 4e9, "latency_ms": 25.0}]
    text = bench.table(rows)
    assert "| s2d-cpu | 2.00 | 4.00 | 25.0 | 2.50 |" in text
    doc = f"intro\n{bench.BEGIN}\nold table\n{bench.END}\noutro\n"
    assert bench.replace_generated(doc, "new") == f"intro\n{bench.BEGIN}\nnew\n{bench.END}\noutro\n"
    with pytest.raises(EventDCError, match="markers"):
        bench.replace_generated("no markers", "new")
    with pytest.raises(EventDCError, match="reference model"):
        bench.table(rows[1:])
