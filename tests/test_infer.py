"""eventdc infer: any size in, the same size out; folder and file inputs agree; clear errors."""

import numpy as np
import pytest
import torch

import trainkit
from trainkit import one_thread  # noqa: F401  (autouse)
from eventdc.checkpoint import load_checkpoint, model_from_checkpoint
from eventdc.cli import main
from eventdc.datasets import EventDCDataset
from eventdc.errors import EventDCError
from eventdc.runtime.batch import as_batch, check_inputs, pad_inputs, predict
from eventdc.runtime.scoring import quantize_depth
from eventdc.io import read_depth, read_rgb, write_depth, write_rgb


@pytest.fixture(scope="module")
def odd(tmp_path_factory):
    """Toy data at 72x40, a size that is not a multiple of 32."""
    return trainkit.toy_dataset(tmp_path_factory.getbasetemp() / "trainkit_toy_72x40", frames=2, width=72, height=40)


@pytest.fixture(scope="module")
def ckpt(tmp_path_factory):
    return trainkit.tiny_checkpoint(tmp_path_factory.getbasetemp(), trainkit.TINY)


def test_pad_inputs_pads_bottom_right_and_predict_crops_back():
    batch = {"rgb": torch.rand(1, 3, 40, 72), "sparse": torch.rand(1, 1, 40, 72), "events": torch.rand(1, 5, 40, 72)}
    padded = pad_inputs(batch, 32)
    assert padded["rgb"].shape[-2:] == (64, 96)
    assert torch.equal(padded["rgb"][..., :40, :72], batch["rgb"])
    assert torch.equal(padded["rgb"][..., 40:, :72], batch["rgb"][..., 39:40, :].expand(-1, -1, 24, -1))
    assert padded["sparse"][..., 40:, :].abs().sum() == 0 and padded["events"][..., :, 72:].abs().sum() == 0
    model = trainkit.TrainkitNet().eval()
    pred = predict(model, batch)
    assert pred.shape == (1, 1, 40, 72)
    with torch.no_grad():
        assert torch.equal(pred, model(padded)["pred"][..., :40, :72])


def test_infer_on_a_non_multiple_of_32_sample_returns_its_size(odd, ckpt, tmp_path):
    out = tmp_path / "out"
    assert main(["infer", "--checkpoint", str(ckpt), "--sample", str(odd), "--out", str(out)]) == 0
    state = load_checkpoint(ckpt)
    model = model_from_checkpoint(state)
    dataset = EventDCDataset(odd, "all", representation=state["config"]["data"]["representation"])
    for i, ref in enumerate(dataset.samples):
        depth = read_depth(out / "depth" / f"{ref.key}.png")
        colour = read_rgb(out / "color" / f"{ref.key}.png")
        assert depth.shape == colour.shape[:2] == (40, 72)
        sample = as_batch(dataset[i])
        expected = quantize_depth(predict(model, sample)[0, 0].numpy())  # the PNG's 1/256 m grid
        np.testing.assert_allclose(depth, expected, atol=1 / 256 + 1e-6)  # one step for a rounding tie


def test_file_inputs_equal_the_dataset_sample(odd, ckpt, tmp_path):
    seq = odd / "toy_000"
    t_us = int((seq / "timestamps.txt").read_text().split()[1])
    out_files, out_dir = tmp_path / "files", tmp_path / "dir"
    assert main(["infer", "--checkpoint", str(ckpt), "--rgb", str(seq / "rgb" / "000000.png"),
                 "--sparse", str(seq / "sparse" / "000000.png"), "--events", str(seq / "events.h5"),
                 "--calib", str(seq / "calib.yaml"), "--timestamp-us", str(t_us), "--out", str(out_files)]) == 0
    assert main(["infer", "--checkpoint", str(ckpt), "--sample", str(seq), "--index", "0",
                 "--out", str(out_dir)]) == 0
    np.testing.assert_array_equal(read_depth(out_files / "depth" / "000000.png"),  # named after --rgb
                                  read_depth(out_dir / "depth" / "toy_000" / "000000.png"))


def test_file_inputs_take_the_points_instants_from_the_calibrations_sweep(tmp_path, rng):
    """``--calib`` with a lidar_sweep gives a deskewing model the same ``sparse_time`` as the dataset does."""
    from eventdc.events.representations import make_representation
    from eventdc.infer import sample_from_files
    from test_dataset import write_swept_dataset

    write_swept_dataset(tmp_path, rng, {"rate_hz": 10.0, "latency_us": 20000})
    seq, voxel = tmp_path / "seq_a", make_representation("voxel", num_bins=5)
    files = [str(seq / "rgb" / "000000.png"), str(seq / "sparse" / "000000.png"), str(seq / "events.h5")]
    expected = EventDCDataset(tmp_path, "train", representation=voxel, point_times=True)[0]
    batch = sample_from_files(*files, voxel, str(seq / "calib.yaml"), 20000, point_times=True)
    assert (expected["sparse_time"] != 0).any()
    torch.testing.assert_close(batch["sparse_time"][0], expected["sparse_time"])
    torch.testing.assert_close(batch["K"][0], expected["K"])
    assert "sparse_time" not in sample_from_files(*files, voxel, str(seq / "calib.yaml"), 20000)  # not needed
    (seq / "calib.yaml").write_text("K: [[40, 0, 23.5], [0, 40, 15.5], [0, 0, 1]]\n")  # no sweep
    assert "sparse_time" not in sample_from_files(*files, voxel, str(seq / "calib.yaml"), 20000, point_times=True)


def test_infer_errors(odd, ckpt, tmp_path, capsys):
    seq = odd / "toy_000"
    write_rgb(tmp_path / "small.png", np.zeros((20, 36, 3), np.uint8))
    args = ["infer", "--checkpoint", str(ckpt), "--out", str(tmp_path / "o")]
    assert main(args + ["--rgb", str(tmp_path / "small.png"), "--sparse", str(seq / "sparse" / "000000.png"),
                        "--events", str(seq / "events.h5")]) == 2
    assert "sparse depth is 72x40 but the RGB image is 36x20" in capsys.readouterr().err
    write_depth(tmp_path / "small_sparse.png", np.zeros((20, 36), np.float32))
    assert main(args + ["--rgb", str(tmp_path / "small.png"), "--sparse", str(tmp_path / "small_sparse.png"),
                        "--events", str(seq / "events.h5")]) == 2
    assert "events are 72x40 but the RGB image is 36x20" in capsys.readouterr().err
    assert main(args + ["--rgb", str(seq / "rgb" / "000000.png")]) == 2
    assert "missing: --sparse, --events" in capsys.readouterr().err
    assert main(args + ["--sample", str(odd), "--index", "99"]) == 2
    assert "no sample with index 99" in capsys.readouterr().err
    with pytest.raises(EventDCError, match="events have 2 channels but the model was trained with 5"):
        check_inputs({"rgb": torch.zeros(1, 3, 8, 8), "events": torch.zeros(1, 2, 8, 8)}, 5)
