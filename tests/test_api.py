"""The Python API: the README's snippet runs as written, and ``model.complete`` gives what
``eventdc infer`` gives on the same files, whatever form (numpy, torch, uint8, float, a stream or
a represented grid) the inputs come in."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import torch

import eventdc
from eventdc.errors import EventDCError
from eventdc.events import EventStream, write_events
from eventdc.io import write_depth, write_rgb

README = Path(__file__).resolve().parents[1] / "README.md"
W, H = 72, 40  # not multiples of 32: "any size"


def readme_snippet() -> str:
    text = README.read_text()
    section = text[text.index("## Python API"):]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> Path:
    """frame.png, lidar.png, rec.raw (EVT 3.0) and calib.yaml (K, a 10 Hz sweep) of one W x H scene."""
    folder = tmp_path_factory.mktemp("api")
    rng = np.random.default_rng(7)
    write_rgb(folder / "frame.png", rng.integers(0, 256, (H, W, 3), dtype=np.uint8))
    sparse = np.where(rng.random((H, W)) < 0.05, rng.uniform(2, 40, (H, W)), 0.0)
    write_depth(folder / "lidar.png", sparse)
    n = 3000
    t = np.sort(rng.integers(1_000, 31_000, n))
    write_events(folder / "rec.raw", EventStream(rng.integers(0, W, n), rng.integers(0, H, n), t,
                                                 rng.integers(0, 2, n), W, H))
    (folder / "calib.yaml").write_text(
        f"K: [[{W}, 0, {(W - 1) / 2}], [0, {W}, {(H - 1) / 2}], [0, 0, 1]]\n"
        "extrinsics: {camera_from_lidar: [[0, -1, 0, 0], [0, 0, -1, 0], [1, 0, 0, 0], [0, 0, 0, 1]]}\n"
        "lidar_sweep: {rate_hz: 10.0, latency_us: 20000}\n")
    return folder


@pytest.fixture(scope="module")
def snippet(inputs) -> dict:
    """The names the README's snippet leaves behind, run in the folder of its files."""
    import os

    cwd = os.getcwd()
    os.chdir(inputs)
    try:
        namespace: dict = {}
        exec(compile(readme_snippet(), str(README), "exec"), namespace)
    finally:
        os.chdir(cwd)
    return namespace


def _infer(inputs: Path, **options) -> np.ndarray:
    """``eventdc infer``'s depth (float, before the PNG) on the snippet's files."""
    from eventdc.checkpoint import load_checkpoint, model_from_checkpoint
    from eventdc.pretrained import resolve_checkpoint
    from eventdc.events.representations import make_representation
    from eventdc.infer import sample_from_files
    from eventdc.runtime.batch import predict

    state = load_checkpoint(resolve_checkpoint("eventdc-tiny"))
    rep = make_representation(**state["config"]["data"]["representation"])
    batch = sample_from_files(str(inputs / "frame.png"), str(inputs / "lidar.png"), str(inputs / "rec.raw"), rep,
                              str(inputs / "calib.yaml"), options.get("timestamp_us"),
                              tuple(state.get("event_window_us") or (-15000, 15000)), point_times=True)
    return predict(model_from_checkpoint(state), batch)[0, 0].numpy()


def test_the_readme_snippet_runs_and_equals_eventdc_infer(snippet, inputs):
    depth = snippet["depth"]
    assert isinstance(depth, np.ndarray) and depth.shape == (H, W) and depth.dtype == np.float32
    assert np.isfinite(depth).all() and (depth > 0).all()
    np.testing.assert_array_equal(depth, _infer(inputs))
    assert isinstance(snippet["model"], eventdc.DepthCompleter) and "eventdc-tiny" in repr(snippet["model"])


def test_any_input_form_gives_the_same_depth(snippet, inputs):
    model, rgb, sparse, events, depth, calib = (snippet[k] for k in ("model", "rgb", "sparse", "events", "depth",
                                                                      "calib"))
    extra = {"K": calib["K"], "sparse_time": eventdc.point_times(sparse, calib)}
    assert (extra["sparse_time"] < 0).sum() == (sparse > 0).sum()  # every point has its instant
    as_torch = model.complete(torch.from_numpy(rgb).permute(2, 0, 1), torch.from_numpy(sparse), events,
                              K=torch.from_numpy(calib["K"]), sparse_time=torch.from_numpy(extra["sparse_time"]))
    assert torch.is_tensor(as_torch) and as_torch.shape == (H, W)
    np.testing.assert_array_equal(as_torch.numpy(), depth)
    as_float = model.complete(rgb.astype(np.float32) / 255.0, sparse[None], events, **extra)
    np.testing.assert_array_equal(as_float, depth)
    grid = model.representation(events, H, W)
    np.testing.assert_array_equal(model.complete(rgb, sparse, grid.numpy(), **extra), depth)
    with pytest.warns(UserWarning, match="sparse_time"):
        undeskewed = model.complete(rgb, sparse, events, K=calib["K"])  # no sweep: the points stay where measured
    assert not np.array_equal(undeskewed, depth)
    t = 16_000
    windowed = model.complete(rgb, sparse, events, timestamp_us=t, **extra)
    np.testing.assert_array_equal(windowed, _infer(inputs, timestamp_us=t))
    assert not np.array_equal(windowed, depth)  # the window kept only part of the events


def test_bad_inputs_are_one_line_errors(snippet):
    model, rgb, sparse, events = (snippet[k] for k in ("model", "rgb", "sparse", "events"))
    cases = [((rgb[:-1], sparse, events), "sparse depth is 72x40 but the RGB image is 72x39"),
             ((rgb, sparse, EventStream.empty(W + 1, H)), "events are 73x40"),
             ((rgb, sparse, np.zeros((3, H, W), np.float32)), "3 channels but the model was trained with 5"),
             ((rgb.astype(np.float32), sparse, events), r"\[0, 1\]"),
             ((rgb, sparse * np.nan, events), "finite"),
             ((rgb[..., 0], sparse, events), "H x W x 3")]
    for args, message in cases:
        with pytest.raises(EventDCError, match=message):
            model.complete(*args, K=np.eye(3))
    with pytest.raises(EventDCError, match="no 'K'.*viewing rays"):
        model.complete(rgb, sparse, events)
    with pytest.raises(EventDCError, match="sparse_time is 73x40 but the RGB image is 72x40"):
        model.complete(rgb, sparse, events, K=np.eye(3), sparse_time=np.zeros((H, W + 1)))
    with pytest.raises(EventDCError, match="sparse_time must be finite seconds"):
        model.complete(rgb, sparse, events, K=np.eye(3), sparse_time=np.full((H, W), np.nan))
    with pytest.raises(EventDCError, match="no events in the window"):
        model.complete(rgb, sparse, events, timestamp_us=10**9)
    with pytest.raises(EventDCError, match="neither a checkpoint file nor the name of shipped"):
        eventdc.load("no-such-weights")


def test_the_api_is_exported_typed_and_documented():
    import inspect

    assert {"load", "read_events", "read_rgb", "read_depth", "write_depth", "read_calib", "point_times",
            "EventDCError"} <= set(eventdc.__all__)
    for fn in (eventdc.load, eventdc.read_events, eventdc.read_calib, eventdc.point_times,
               eventdc.DepthCompleter.complete):
        sig = inspect.signature(fn)
        assert fn.__doc__ and sig.return_annotation is not inspect.Signature.empty
        assert all(p.annotation is not inspect.Parameter.empty for p in sig.parameters.values() if p.name != "self")
