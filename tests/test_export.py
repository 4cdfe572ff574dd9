"""eventdc export: ONNX that onnxruntime runs and that matches PyTorch on a real sample."""

import json

import numpy as np
import onnx
import pytest
import torch

import trainkit
from trainkit import one_thread  # noqa: F401  (autouse)
from eventdc.checkpoint import load_checkpoint, model_from_checkpoint
from eventdc.cli import main
from eventdc.datasets import EventDCDataset
from eventdc.export import export_onnx
from eventdc.runtime.batch import as_batch, pad_inputs, predict
from eventdc.runtime.onnx import ort_feeds, ort_session


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    return tmp_path_factory.getbasetemp()


def test_onnx_export_of_eventdc_tiny_matches_torch_on_a_real_sample(base, tmp_path, capsys):
    ckpt = trainkit.tiny_checkpoint(base, trainkit.TINY)
    data = base / "trainkit_toy"
    out = tmp_path / "model.onnx"
    assert main(["export", "--checkpoint", str(ckpt), "--format", "onnx", "--out", str(out),
                 "--data", str(data), "--runs", "3", "--warmup", "1"]) == 0
    printed = capsys.readouterr().out
    assert "max |ORT - torch|" in printed and "onnxruntime" in printed and " ms" in printed
    proto = onnx.load(str(out))
    assert proto.opset_import[0].version >= 17
    meta = {p.key: json.loads(p.value) for p in proto.metadata_props}
    assert meta["eventdc_model_spec"]["name"] == trainkit.TINY
    state = load_checkpoint(ckpt)
    model = model_from_checkpoint(state)
    session = ort_session(out)
    for i in range(2):
        sample = as_batch(EventDCDataset(data, "val", representation=meta["representation"])[i])
        got = session.run(["pred"], ort_feeds(session, pad_inputs(sample)))[0]
        assert np.abs(got - predict(model, sample).numpy()).max() <= 1e-3


def test_dynamic_export_runs_at_another_size(base, tmp_path):
    ckpt = trainkit.tiny_checkpoint(base)
    out = tmp_path / "dyn.onnx"
    assert main(["export", "--checkpoint", str(ckpt), "--out", str(out), "--data", str(base / "trainkit_toy"),
                 "--dynamic", "--runs", "1", "--warmup", "0"]) == 0
    model = model_from_checkpoint(load_checkpoint(ckpt))
    batch = {"rgb": torch.rand(2, 3, 96, 128), "sparse": torch.rand(2, 1, 96, 128) * 20,
             "events": torch.randn(2, 5, 96, 128)}
    session = ort_session(out)
    got = session.run(["pred"], ort_feeds(session, batch))[0]
    np.testing.assert_allclose(got, predict(model, batch).numpy(), atol=1e-3)


def test_export_onnx_on_a_given_sample_without_parity_or_latency(base, tmp_path):
    ckpt = trainkit.tiny_checkpoint(base)
    sample = {"rgb": torch.rand(1, 3, 50, 70), "sparse": torch.rand(1, 1, 50, 70) * 20,
              "events": torch.randn(1, 5, 50, 70)}
    report = export_onnx(ckpt, tmp_path / "a.onnx", sample, check_parity=False)
    assert report["size_hw"] == (64, 96) and report["max_diff_m"] is None and report["ort_ms"] is None
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.onnx"]
    report = export_onnx(ckpt, tmp_path / "b.onnx", sample, runs=1, warmup=0)
    assert 0 <= report["max_diff_m"] <= 1e-3 and report["ort_ms"] > 0 and report["torch_ms"] > 0
    session = ort_session(tmp_path / "b.onnx")
    got = session.run(["pred"], ort_feeds(session, pad_inputs(sample)))[0][..., :50, :70]
    model = model_from_checkpoint(load_checkpoint(ckpt))
    assert np.abs(got - predict(model, sample).numpy()).max() == pytest.approx(report["max_diff_m"], abs=1e-6)


def test_failed_parity_writes_no_file(base, tmp_path, capsys, monkeypatch):
    import eventdc.export

    ckpt = trainkit.tiny_checkpoint(base)
    out = tmp_path / "model.onnx"
    real = eventdc.export.predict
    monkeypatch.setattr(eventdc.export, "predict", lambda model, batch: real(model, batch) + 1.0)  # 1 m off
    assert main(["export", "--checkpoint", str(ckpt), "--out", str(out), "--data", str(base / "trainkit_toy")]) == 2
    monkeypatch.undo()
    assert "parity check failed" in capsys.readouterr().err
    assert not out.exists() and not list(tmp_path.iterdir())
    assert main(["export", "--checkpoint", str(ckpt), "--out", str(out), "--format", "tflite"]) == 2
    assert "unknown format 'tflite'" in capsys.readouterr().err


def _tiny_batch(seed: int) -> dict:
    """A random 64x64 input for eventdc-tiny: RGB, 10 % LiDAR, events, the points' instants and K."""
    g = torch.Generator().manual_seed(seed)
    sparse = (torch.rand(1, 1, 64, 64, generator=g) * 40 + 2) * (torch.rand(1, 1, 64, 64, generator=g) < 0.1)
    return {"rgb": torch.rand(1, 3, 64, 64, generator=g), "sparse": sparse,
            "events": torch.randn(1, 5, 64, 64, generator=g),
            "sparse_time": -0.025 * torch.rand(1, 1, 64, 64, generator=g) * (sparse > 0),
            "K": torch.tensor([[[64.0, 0.0, 31.5], [0.0, 64.0, 31.5], [0.0, 0.0, 1.0]]])}


@pytest.mark.parametrize("branch,correlation,event_time", [(False, 0, False), (True, 0, False), (False, 3, False),
                                                            (False, 0, True)])
def test_the_deskew_exports_with_the_points_instants_as_an_input(tmp_path, branch, correlation, event_time):
    from eventdc.models import build_model
    from eventdc.runtime.onnx import model_to_onnx

    torch.manual_seed(0)
    model = build_model("eventdc-tiny", deskew_max_px=8, velocity_branch=branch, event_correlation=correlation,
                        guide_event_time=event_time).eval()
    if correlation or event_time:  # so that the cue reaches the output: the zero-initialised output layer, randomised
        torch.nn.init.normal_(model.residual_head.out.weight, std=0.05)
    head = model.residual_head
    with torch.no_grad():  # a velocity that moves points by several pixels, as a trained one does
        bias, k = (head.velocity_out.bias, 0) if branch else (head.out.bias, head._velocity_channel)
        bias[k], bias[k + 1] = 2.0, -1.0
    batch = _tiny_batch(seed=1)
    model_to_onnx(model, batch, tmp_path / "deskew.onnx")
    session = ort_session(tmp_path / "deskew.onnx")
    assert {i.name for i in session.get_inputs()} == {"rgb", "sparse", "events", "sparse_time", "K"}
    with torch.no_grad():
        expected = model(batch)["pred"].numpy()
    got = session.run(None, ort_feeds(session, batch))[0]
    np.testing.assert_allclose(got, expected, rtol=1e-4, atol=1e-4)
    ops = {node.op_type for node in onnx.load(str(tmp_path / "deskew.onnx")).graph.node}
    assert "DeformConv" in ops and "GridSample" not in ops  # the default opset 19
    assert "If" not in ops  # the scatter's constant rank check, inlined


def test_inline_constant_ifs_keeps_what_the_graph_computes():
    """An If on a constant condition becomes the branch it takes (one reading an outer value, one a
    constant of its own); a non-constant If stays; the condition goes once nothing reads it."""
    from onnx import TensorProto, helper

    from eventdc.runtime.onnx import inline_constant_ifs

    def branch(name, op, value):
        const = helper.make_node("Constant", [], [f"{name}_c"], value=helper.make_tensor("v", TensorProto.FLOAT, [1], [value]))
        node = helper.make_node(op, ["x", f"{name}_c"], [f"{name}_y"])
        return helper.make_graph([const, node], name, [], [helper.make_tensor_value_info(f"{name}_y", TensorProto.FLOAT, None)])

    cond = helper.make_node("Constant", [], ["cond"], value=helper.make_tensor("c", TensorProto.BOOL, [], [True]))
    flag = helper.make_node("Greater", ["x_sum", "zero"], ["flag"])
    nodes = [cond, helper.make_node("ReduceSum", ["x"], ["x_sum"], keepdims=0),
             helper.make_node("Constant", [], ["zero"], value=helper.make_tensor("z", TensorProto.FLOAT, [], [0.0])), flag,
             helper.make_node("If", ["cond"], ["a"], then_branch=branch("t1", "Add", 10.0), else_branch=branch("e1", "Mul", 0.0)),
             helper.make_node("If", ["flag"], ["b"], then_branch=branch("t2", "Add", 1.0), else_branch=branch("e2", "Sub", 1.0)),
             helper.make_node("Add", ["a", "b"], ["y"])]
    graph = helper.make_graph(nodes, "g", [helper.make_tensor_value_info("x", TensorProto.FLOAT, [2])],
                              [helper.make_tensor_value_info("y", TensorProto.FLOAT, [2])])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    onnxruntime = pytest.importorskip("onnxruntime")
    x = np.array([1.0, -3.0], np.float32)
    before = onnxruntime.InferenceSession(model.SerializeToString(), providers=["CPUExecutionProvider"]).run(None, {"x": x})[0]
    assert inline_constant_ifs(model.graph) == 1
    onnx.checker.check_model(model)
    after = onnxruntime.InferenceSession(model.SerializeToString(), providers=["CPUExecutionProvider"]).run(None, {"x": x})[0]
    np.testing.assert_array_equal(after, before)
    np.testing.assert_array_equal(after, (x + 10) + (x - 1))  # sum(x) < 0: the second If's else branch
    kinds = [n.op_type for n in model.graph.node]
    assert kinds.count("If") == 1 and "cond" not in {o for n in model.graph.node for o in n.output}


def _assert_onnx_parity(model, batch: dict, path) -> None:
    """``model`` exported on ``batch`` gives its PyTorch prediction in ONNX Runtime, to 1e-4."""
    from eventdc.runtime.onnx import model_to_onnx

    model_to_onnx(model, batch, path)
    session = ort_session(path)
    with torch.no_grad():
        expected = model(batch)["pred"].numpy()
    np.testing.assert_allclose(session.run(None, ort_feeds(session, batch))[0], expected, rtol=1e-4, atol=1e-4)


def test_mean_fill_and_dilated_propagation_export(tmp_path):
    from eventdc.models import build_model

    torch.manual_seed(0)
    model = build_model("eventdc-tiny", fill="mean", propagation_dilations=(1, 2, 4)).eval()
    with torch.no_grad():  # propagation weights that spread, as trained ones do
        model.residual_head.out.weight[-9:].normal_(0, 0.3)
    _assert_onnx_parity(model, _tiny_batch(seed=2), tmp_path / "options.onnx")


@pytest.mark.parametrize("residual", [False, True])
def test_depth_integration_and_deeper_head_export(tmp_path, residual):
    from eventdc.models import build_model

    torch.manual_seed(0)
    model = build_model("eventdc-tiny", integration_steps=4, integration_residual=residual, residual_blocks=1).eval()
    head = model.residual_head
    with torch.no_grad():  # gradients and weights that move the depth, as trained ones do
        k = head._integration_channel
        head.out.weight[k:k + 3].normal_(0, 0.3)
    _assert_onnx_parity(model, _tiny_batch(seed=3), tmp_path / "integrate.onnx")


def test_velocity_pooling_exports(tmp_path):
    """Design round 18's pooled velocity (off in every preset) runs in ONNX Runtime as in PyTorch."""
    from eventdc.models import build_model

    torch.manual_seed(0)
    model = build_model("eventdc-tiny", velocity_pooling=5).eval()
    head = model.residual_head
    v, k = head._velocity_channel, head._pooling_channel
    with torch.no_grad():  # velocities, confidences and blends that vary per pixel (a uniform velocity pools to itself)
        head.out.bias[v], head.out.bias[v + 1] = 2.0, -1.0
        head.out.weight[v:v + 2].normal_(0, 0.5)
        head.out.weight[k:k + 2].normal_(0, 0.3)
    batch = _tiny_batch(seed=4)
    _assert_onnx_parity(model, batch, tmp_path / "pooling.onnx")
    head.velocity_pooling = 0  # the same weights without the pooling predict otherwise: the test sees it
    with torch.no_grad():
        unpooled = model(batch)["pred"]
        head.velocity_pooling = 5
        assert (model(batch)["pred"] - unpooled).abs().max() > 1e-3
