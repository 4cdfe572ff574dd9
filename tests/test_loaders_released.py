"""The released EventDC folder layout: the eventdc-released loader."""

import cv2
import numpy as np
import pytest
import torch

from eventdc.datasets import Augment, build_dataset
from eventdc.errors import EventDCError
from eventdc.events.stream import EventStream
from eventdc.io import write_depth, write_rgb
from eventdc.viz import event_frame_image

W, H = 32, 16
K = [[20.0, 0, 15.5], [0, 20.0, 7.5], [0, 0, 1]]


def write_released(root, names=("seq_a/000000", "seq_a/000001", "seq_b/000000"), event_folder="event"):
    events = EventStream.from_arrays([1, 5, 5, 9], [2, 3, 3, 4], [0, 1, 2, 3], [1, -1, -1, 1], W, H)
    for k, name in enumerate(names):
        rgb = np.full((H, W, 3), 10 * k, np.uint8)
        write_rgb(root / "train" / "rgb" / f"{name}.png", rgb)
        gt = np.full((H, W), 3.0 + k, np.float32)
        write_depth(root / "train" / "gt" / f"{name}.png", gt)
        write_depth(root / "train" / "sparse" / f"{name}.png", np.where(np.arange(W) % 4 == 0, gt, 0))
        write_rgb(root / "train" / event_folder / f"{name}.png", event_frame_image(events))
    return events


def test_released_loader_values(tmp_path):
    write_released(tmp_path)
    ds = build_dataset("eventdc-released", root=tmp_path, split="train", intrinsics=K)
    assert len(ds) == 3
    item = ds[2]
    assert item["meta"]["sequence"] == "seq_b"
    assert torch.all(item["gt"] == 5.0) and int((item["sparse"] > 0).sum()) == H * W // 4
    np.testing.assert_allclose(item["K"].numpy(), K)
    # The event frame is the event_frame representation: white, blue = ON at (1,2), (9,4); red = OFF at (5,3).
    ev = item["events"]
    assert ev.shape == (3, H, W)
    assert ev[:, 2, 1].tolist() == [0, 0, 1] and ev[:, 3, 5].tolist() == [1, 0, 0] and ev[:, 0, 0].tolist() == [1, 1, 1]
    pol = build_dataset("eventdc-released", root=tmp_path, split="train", intrinsics=K, event_channels="polarity")[2]
    on, off = pol["events"]
    assert int(on.sum()) == 2 and on[2, 1] == 1 and on[4, 9] == 1 and int(off.sum()) == 1 and off[3, 5] == 1


def test_released_augmentation_moves_event_frames_with_pixels(tmp_path):
    write_released(tmp_path)
    ds = build_dataset("eventdc-released", root=tmp_path, split="train", intrinsics=[20.0, 20.0, 15.5, 7.5],
                       event_channels="polarity", augment=Augment(crop_size=(8, 16), hflip=False))
    for i in range(3):
        item, raw = ds[i], ds.raw(i)
        # Find the crop from K and check the events moved with it.
        x0, y0 = int(15.5 - item["K"][0, 2]), int(7.5 - item["K"][1, 2])
        on_full = np.zeros((H, W))
        on_full[2, 1] = on_full[4, 9] = 1
        np.testing.assert_array_equal(item["events"][0].numpy(), on_full[y0:y0 + 8, x0:x0 + 16])
        assert raw["events"].width == W


def test_configurable_names_and_intrinsics_folder(tmp_path):
    write_released(tmp_path, names=("000007",), event_folder="event_frames")
    (tmp_path / "train" / "calib").mkdir()
    (tmp_path / "train" / "calib" / "000007.txt").write_text("10 0 5 0 10 4 0 0 1")
    ds = build_dataset("eventdc-released", root=tmp_path / "train", folders={"events": "event_frames"},
                       intrinsics_folder="calib")
    assert ds.raw(0)["K"][0, 2] == 5.0
    with pytest.raises(EventDCError, match="have no events file"):
        build_dataset("eventdc-released", root=tmp_path / "train", intrinsics=K)
    with pytest.raises(EventDCError, match="no intrinsics"):
        build_dataset("eventdc-released", root=tmp_path / "train", folders={"events": "event_frames"})


def test_depth_scale_and_size_mismatch(tmp_path):
    write_released(tmp_path, names=("a",))
    d = tmp_path / "train"
    cv2.imwrite(str(d / "gt" / "a.png"), np.full((H, W), 1000, np.uint16))  # millimetres
    ds = build_dataset("eventdc-released", root=tmp_path, split="train", intrinsics=K, depth_scale=1000)
    assert ds.raw(0)["gt"][0, 0] == 1.0
    cv2.imwrite(str(d / "sparse" / "a.png"), np.zeros((H, W + 1), np.uint16))
    with pytest.raises(EventDCError, match="sparse is 33x16 but rgb is 32x16"):
        ds.raw(0)
