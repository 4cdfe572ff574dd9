"""SigNet: the selective scan against its defining loop and a closed form, the scan orders, IP-Basic in
PyTorch against OpenCV's, the degradation bridge, the selective guidance, completion as enhancement
(a fresh model returns its coarse depth; a perfect coarse depth is kept through training), positive
output, ONNX parity, and a train + eval round trip."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
import torch

import trainkit
from trainkit import one_thread  # noqa: F401  (autouse: one torch thread for these small inputs)
from eventdc.runtime.batch import synthetic_batch
from eventdc.cli import main
from eventdc.errors import EventDCError
from eventdc.losses import build_loss
from eventdc.models import build_model
from eventdc.models.baselines import conditional_mamba, ipbasic, signet
from eventdc.ops import selective_scan


def _scan_inputs(b, length, d, n, seed):
    g = torch.Generator().manual_seed(seed)
    u = torch.randn(b, length, d, generator=g)
    delta = torch.nn.functional.softplus(torch.randn(b, length, d, generator=g))
    A = -torch.exp(torch.randn(d, n, generator=g))
    B, C = torch.randn(b, length, n, generator=g), torch.randn(b, length, n, generator=g)
    return u, delta, A, B, C, torch.randn(d, generator=g)


def _naive_scan(u, delta, A, B, C, D):
    """The recurrence token by token, as Mamba defines it."""
    h = torch.zeros(u.shape[0], u.shape[2], A.shape[1], dtype=u.dtype)
    ys = []
    for t in range(u.shape[1]):
        h = torch.exp(delta[:, t, :, None] * A) * h + delta[:, t, :, None] * B[:, t, None, :] * u[:, t, :, None]
        ys.append((h * C[:, t, None, :]).sum(-1) + D * u[:, t])
    return torch.stack(ys, 1)


# -- the selective scan -------------------------------------------------------------------------
@pytest.mark.parametrize("length", [1, 2, 5, 16, 37, 64])
def test_selective_scan_matches_the_naive_loop(length):
    inputs = _scan_inputs(2, length, 6, 4, seed=length)
    torch.testing.assert_close(selective_scan(*inputs), _naive_scan(*inputs), rtol=0, atol=1e-5)


def test_time_invariant_scan_is_a_causal_convolution():
    # Constant Δ, B, C: y_t = Σ_j (C · exp(jΔA) ΔB) u_{t−j} + D u_t, an LTI filter.
    length, d, n = 20, 3, 5
    u, _, A, _, _, D = _scan_inputs(1, length, d, n, seed=1)
    delta, b, c = torch.full((1, length, d), 0.3), torch.randn(n), torch.randn(n)
    y = selective_scan(u, delta, A, b.expand(1, length, n), c.expand(1, length, n), D)
    taps = torch.stack([(c * torch.exp(j * 0.3 * A) * 0.3 * b).sum(-1) for j in range(length)])  # length×d
    want = torch.stack([(taps[:t + 1].flip(0) * u[0, :t + 1]).sum(0) for t in range(length)]) + D * u[0]
    torch.testing.assert_close(y[0], want, rtol=0, atol=1e-5)


def test_scan_orders_visit_every_pixel_once_in_the_stated_order():
    h, w = 3, 4
    grid = torch.arange(h * w, dtype=torch.float32).view(1, 1, h, w)
    expected = {0: grid.flatten(), 2: grid[0, 0].t().flatten()}
    expected[1], expected[3] = expected[0].flip(0), expected[2].flip(0)
    for k in range(4):
        seq = conditional_mamba.to_sequence(grid, k)
        assert seq[0, :, 0].tolist() == expected[k].tolist(), k
        torch.testing.assert_close(conditional_mamba.from_sequence(seq, k, h, w), grid)


def test_mamba_state_parameters_come_from_the_condition():
    torch.manual_seed(0)
    block = conditional_mamba.ConditionalMamba2d(8, 5, state=4, directions=2).eval()
    x, cond = torch.randn(1, 8, 4, 6), torch.randn(1, 5, 4, 6)
    with torch.no_grad():
        base, other = block(x, cond), block(x, cond + torch.randn_like(cond))
        delta, b_vec, c_vec = block.state_parameters(cond)
    assert not torch.allclose(base, other)  # the same tokens, another degradation: another output
    assert delta.shape == (1, 2 * 16, 4, 6) and (delta > 0).all()
    assert b_vec.shape == c_vec.shape == (1, 2, 4, 4, 6)


# -- densification --------------------------------------------------------------------------------
@pytest.mark.parametrize("extrapolate", [True, False])
def test_ip_basic_in_torch_equals_the_opencv_pipeline(extrapolate):
    rng = np.random.default_rng(3)
    for (h, w), density in [((40, 48), 0.05), ((37, 53), 0.1), ((96, 64), 0.01)]:
        sparse = (rng.random((h, w)) * 60 + 1).astype(np.float32) * (rng.random((h, w)) < density)
        want = ipbasic.ip_basic_fill(sparse, extrapolate=extrapolate, blur="gaussian")
        got = ipbasic.ip_basic_fill_torch(torch.from_numpy(sparse)[None, None], extrapolate=extrapolate)[0, 0]
        assert ((got.numpy() == 0) == (want == 0)).all()  # the same pixels left empty
        np.testing.assert_allclose(got.numpy(), want, rtol=0, atol=1e-4)  # float32 rounding at ~100 m


def test_median_network_is_a_median():
    # 0-1 principle: a comparator network sorts every input iff it sorts every 0-1 input. All 2^25
    # 0-1 inputs at once, bit-sliced: bit m of wire i is bit i of the input index m.
    words = np.arange(2 ** 25 // 64, dtype=np.uint64)
    in_word = [np.uint64(sum(1 << b for b in range(64) if (b >> i) & 1)) for i in range(6)]
    wires = [np.full_like(words, in_word[i]) if i < 6 else np.where((words >> np.uint64(i - 6)) & np.uint64(1),
             np.uint64(2 ** 64 - 1), np.uint64(0)) for i in range(25)]
    full, pruned = list(wires), list(wires)
    for network, v in ((ipbasic._batcher_pairs(25), full), (ipbasic._MEDIAN_25, pruned)):
        for i, j in network:
            v[i], v[j] = v[i] & v[j], v[i] | v[j]
    assert all(not (full[i] & ~full[i + 1]).any() for i in range(24))  # sorted, so wire 12 is the median
    assert (pruned[12] == full[12]).all()
    x = torch.randint(0, 6, (1, 1, 23, 29)).float()  # many ties
    np.testing.assert_array_equal(ipbasic._median_5(x)[0, 0].numpy(), cv2.medianBlur(x[0, 0].numpy(), 5))


def test_densify_is_dense_wherever_there_is_a_point():
    sparse = torch.zeros(2, 1, 64, 80)
    sparse[0, 0, 50, 10] = 7.0  # one point: IP-Basic leaves most of the frame empty
    coarse = signet.densify(sparse)
    assert (coarse[0] > 0).all() and (coarse[1] == 0).all()
    near = ipbasic.ip_basic_fill(sparse[0, 0].numpy(), extrapolate=True, blur="gaussian")
    filled = near > 0
    assert 0 < filled.mean() < 0.5
    np.testing.assert_allclose(coarse[0, 0].numpy()[filled], near[filled], atol=1e-4)


# -- degradation bridge and guidance ------------------------------------------------------------
def test_degradation_bridge_closed_forms():
    torch.manual_seed(4)
    depth = torch.rand(2, 1, 6, 7) * 10 + 1
    identity = torch.zeros(2, 9, 6, 7)
    identity[:, 4] = 1.0
    assert float(signet.degradation_bridge_loss(identity, depth, depth + 0.5)) == pytest.approx(0.5, abs=1e-6)
    box = torch.full((2, 9, 6, 7), 1 / 9)
    padded = torch.nn.functional.pad(depth, (1, 1, 1, 1), mode="replicate")
    blurred = torch.nn.functional.avg_pool2d(padded, 3, 1)
    assert float(signet.degradation_bridge_loss(box, depth, blurred)) == pytest.approx(0.0, abs=1e-6)
    # An image without points (coarse depth 0) does not count.
    coarse = blurred.clone()
    coarse[1] = 0
    assert float(signet.degradation_bridge_loss(box, depth + 0.0, coarse)) == pytest.approx(0.0, abs=1e-6)


def test_selective_guidance_adds_nothing_from_a_flat_image():
    torch.manual_seed(5)
    guide = signet.SelectiveGuidance(6, 4)
    depth_feat, degradation = torch.randn(1, 6, 8, 9), torch.randn(1, 4, 8, 9)
    flat = torch.full((1, 6, 8, 9), 0.37)
    torch.testing.assert_close(guide(depth_feat, flat, degradation), depth_feat + guide.proj.bias.view(1, -1, 1, 1))
    edge = flat.clone()
    edge[..., 4:] = 2.0  # a vertical edge: guidance only near it
    diff = (guide(depth_feat, edge, degradation) - guide(depth_feat, flat, degradation)).abs().sum((0, 1, 2))
    assert (diff[3:5] > 0).all() and (diff[:3] == 0).all() and (diff[5:] == 0).all()


def test_positive_depth_is_the_identity_above_the_floor_and_positive_below():
    x = torch.tensor([-1e6, -5.0, 0.0, 0.005, 0.01, 0.02, 30.0])
    y = signet.positive_depth(x, 0.01)
    assert (y > 0).all() and torch.isfinite(y).all()
    torch.testing.assert_close(y[-3:], x[-3:])
    assert float(y[2]) == pytest.approx(0.005) and (y[:-1] <= y[1:]).all()  # 0.01²/0.02, monotone


# -- completion as enhancement -----------------------------------------------------------------
def _batch(width=48, height=32, seed=0):
    b = synthetic_batch(width, height, batch=2, seed=seed)
    b["gt"] = torch.rand(2, 1, height, width, generator=torch.Generator().manual_seed(seed)) * 20 + 1
    return b


def test_a_fresh_model_returns_the_ip_basic_coarse_depth():
    torch.manual_seed(6)
    model = build_model("signet-cpu").eval()
    batch = _batch()
    with torch.no_grad():
        out = model(batch)
    torch.testing.assert_close(out["pred"], out["coarse"], rtol=1e-6, atol=0)
    for i in range(2):
        ref = ipbasic.ip_basic_fill(batch["sparse"][i, 0].numpy(), extrapolate=True, blur="gaussian")
        np.testing.assert_allclose(out["pred"][i, 0].numpy()[ref > 0], ref[ref > 0], atol=1e-4)


def test_a_perfect_coarse_depth_is_kept_while_the_degradation_learns():
    torch.manual_seed(7)
    model = build_model("signet-cpu")
    batch = _batch(seed=1)
    batch["gt"] = signet.densify(batch["sparse"])  # the coarse depth is already the target
    loss = build_loss({"w_re": 1, "w_str": 0, "w_mot": 0})
    opt = torch.optim.Adam(model.parameters(), 1e-2)
    kernels, bridges = [], []
    for _ in range(5):
        out = model(batch)
        total, terms = loss(out, batch)
        opt.zero_grad()
        total.backward()
        opt.step()
        kernels.append(out["degradation_kernel"].detach())
        bridges.append(float(terms["aux_bridge"]))
        torch.testing.assert_close(out["pred"], batch["gt"], rtol=1e-6, atol=0)  # nothing to enhance
    assert float(terms["re"]) == pytest.approx(0.0, abs=1e-9)
    assert not torch.allclose(kernels[0], kernels[-1]) and bridges[-1] < bridges[0]
    model.eval()
    with torch.no_grad():
        torch.testing.assert_close(model(batch)["pred"], batch["gt"], rtol=1e-6, atol=0)


def test_bridge_term_reaches_the_loss_and_output_stays_positive():
    torch.manual_seed(8)
    model = build_model("signet-cpu", bridge_weight=0.25)
    batch = _batch(seed=2)
    out = model(batch)
    total, terms = build_loss({"w_re": 1, "w_str": 1, "w_mot": 0.1})(out, batch)
    want = 0.25 * signet.degradation_bridge_loss(out["degradation_kernel"].detach(), out["pred"].detach(), out["coarse"])
    assert float(terms["aux_bridge"]) == pytest.approx(float(want), rel=1e-6)
    assert float(total.detach()) == pytest.approx(float(terms["re"] + terms["aux_bridge"]), rel=1e-6)
    assert "aux_losses" not in model.eval()(batch)
    with torch.no_grad():
        model.head.bias.fill_(-100.0)  # a correction far below zero depth
        pred = model(batch)["pred"]
    assert (pred > 0).all() and torch.isfinite(pred).all()


def test_bad_options_are_refused():
    for options, message in [({"blocks": 0}, "blocks"), ({"bridge_weight": -1}, "bridge_weight"),
                             ({"kernel_size": 4}, "kernel_size"), ({"directions": 3}, "directions")]:
        with pytest.raises(EventDCError, match=message):
            build_model("signet-cpu", **options)
    with pytest.raises(EventDCError, match="multiples of 16"):
        build_model("signet-cpu")({k: v[..., :24, :24] for k, v in _batch().items()})


# -- deployment and the CLI ---------------------------------------------------------------------
def test_signet_exports_to_onnx_and_matches_torch(tmp_path):
    from eventdc.runtime.onnx import model_to_onnx, ort_feeds, ort_session

    torch.manual_seed(9)
    model = build_model("signet-cpu").eval()
    with torch.no_grad():
        model.head.weight.normal_(0, 0.05)  # a trained-like head, so the whole network matters
    batch = {k: v for k, v in _batch(64, 48).items() if k in ("rgb", "sparse", "K")}
    batch = {k: v[:1] for k, v in batch.items()}
    with torch.no_grad():
        want = model(batch)["pred"].numpy()
    model_to_onnx(model, batch, tmp_path / "m.onnx")
    session = ort_session(tmp_path / "m.onnx", threads=1)
    got = session.run(None, ort_feeds(session, batch))[0]
    np.testing.assert_allclose(got, want, rtol=1e-3, atol=1e-3)


def test_signet_trains_and_evaluates_from_its_checkpoint(tmp_path_factory, tmp_path):
    base = tmp_path_factory.getbasetemp()
    ckpt = trainkit.tiny_checkpoint(base, model="signet-cpu")
    out = tmp_path / "eval.json"
    args = ["eval", "--data", str(base / "trainkit_toy"), "--split", "val", "--checkpoint", str(ckpt), "--json", str(out)]
    assert main(args) == 0
    assert np.isfinite(json.loads(out.read_text())["all"]["rmse_mm"])
