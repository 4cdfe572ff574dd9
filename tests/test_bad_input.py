"""Bad input, case by case: every event reader and the depth PNG decoder turn truncated or corrupt
files, wrong magic, out-of-range coordinates, unsorted timestamps, NaN/inf, mismatched sizes and
8-bit-as-16-bit depth into one EventDCError naming the file; empty input gives empty output; every
registered model predicts finite depth from zero LiDAR points and zero events.

(The fuzz tests in test_fuzz.py cover random damage; these pin down each named failure and its
message. test_events_io.py has the cases on the real recordings.)
"""

from __future__ import annotations

import struct
import zipfile

import cv2
import h5py
import numpy as np
import pytest
import torch

from test_fuzz import (aedat4_bytes, dat_bytes, evt2_bytes, evt3_bytes, mvsec_file, small_stream)
from eventdc.cli import main
from eventdc.errors import EventDCError
from eventdc.events import DsecEventFile, EventStream, make_representation, read_events, write_events
from eventdc.events.formats.aedat4 import MAGIC as AEDAT4_MAGIC
from eventdc.io import read_depth, write_depth

EV = small_stream()


def fails(path, match: str, **options) -> EventDCError:
    """``read_events(path)`` raises an EventDCError matching ``match`` whose message names the file."""
    with pytest.raises(EventDCError, match=match) as info:
        read_events(path, **options)
    assert str(path) in str(info.value) and info.value.path == str(path)
    return info.value


def with_columns(x=None, y=None, t=None, p=None, width=EV.width, height=EV.height) -> EventStream:
    """EV with some columns replaced, unchecked (to write invalid files with valid writers)."""
    cols = [c if c is not None else d for c, d in zip((x, y, t, p), EV.columns())]
    return EventStream(*cols, width, height)


# -- Prophesee RAW: EVT 2.0 / EVT 3.0 ----------------------------------------------------------------
def test_evt2_bad_input(tmp_path):
    good = evt2_bytes(EV)
    path = tmp_path / "e.raw"
    path.write_bytes(good[:-3])
    fails(path, r"truncated EVT 2.0 data: \d+ bytes is not a whole number of 4-byte words")
    path.write_bytes(b"\x00" * 64)
    fails(path, "no '%' header")
    path.write_bytes(good.replace(b"% evt 2.0", b"% evt 9.0").replace(b"format EVT2", b"format EVTX"))
    fails(path, "unsupported RAW encoding '9.0'")
    path.write_bytes(good.replace(b"% format EVT2;width=24;height=16\n", b""))
    fails(path, "gives no sensor size; pass width and height")
    assert read_events(path, width=24, height=16) == EV  # ... which then reads
    far = EventStream([30], [2], [5000], [1], 40, 16)  # x = 30 on what the header calls 24 wide
    path.write_bytes(evt2_bytes(far).replace(b"width=40", b"width=24"))
    fails(path, r"event 0 at \(x=30, y=2\) lies outside the 24x16 sensor")
    back = np.array([(0x8 << 28) | 100, (1 << 28) | (3 << 11) | 2, (0x8 << 28) | 99, (1 << 28) | (4 << 11) | 2], "<u4")
    path.write_bytes(b"% evt 2.0\n% geometry 24x16\n" + back.tobytes())
    stepped = read_events(path)  # a TIME_HIGH one step back: sorted (bounded window), never refused
    assert stepped.t.tolist() == [99 * 64, 100 * 64] and stepped.x.tolist() == [4, 3]
    path.write_bytes(b"% evt 2.0\n% geometry 0x16\n")
    fails(path, "no sensor size")


def test_evt3_bad_input(tmp_path):
    ev = small_stream(span_us=2000, t0=4096 * 3)
    good = evt3_bytes(ev)
    path = tmp_path / "e.raw"
    path.write_bytes(good[:-1])
    fails(path, "truncated EVT 3.0 data")
    words = np.array([(0x8 << 12) | 1, 5, (0x2 << 12) | 2000], "<u2")  # ADDR_X 2000 on a 24-wide sensor
    path.write_bytes(b"% evt 3.0\n% geometry 24x16\n" + words.tobytes())
    fails(path, r"\(x=2000, y=5\) lies outside the 24x16 sensor")
    vector = np.array([(0x8 << 12) | 1, 5, (0x3 << 12) | 20, (0x4 << 12) | 0xFFF], "<u2")  # 12 events from x=20
    path.write_bytes(b"% evt 3.0\n% geometry 24x16\n" + vector.tobytes())
    fails(path, r"\(x=24, y=5\) lies outside .* \(8 such events\)")
    path.write_bytes(b"% evt 3.0\n% geometry 24x16\n")  # a header and no events: an empty stream
    empty = read_events(path)
    assert len(empty) == 0 and (empty.width, empty.height) == (24, 16)


# -- DAT ---------------------------------------------------------------------------------------------
def test_dat_bad_input(tmp_path):
    good = dat_bytes(EV)
    header_end = good.index(b"\x0c\x08")
    path = tmp_path / "e.dat"
    path.write_bytes(good[:-5])
    fails(path, "truncated DAT data: .* not a whole number of 8-byte records")
    path.write_bytes(good[:header_end])
    fails(path, "ends after its header")
    path.write_bytes(good[:header_end] + b"\x0c\x10" + good[header_end + 2:])
    fails(path, "DAT event size is 16 bytes")
    far = dat_bytes(EventStream([3, 30], [1, 1], [10, 20], [1, 1], 40, 16)).replace(b"Width 40", b"Width 24")
    path.write_bytes(far)
    fails(path, r"\(x=30, y=1\) lies outside the 24x16 sensor")
    path.write_bytes(dat_bytes(with_columns(t=EV.t[::-1].copy())))
    fails(path, "timestamps decrease")


# -- AEDAT 4.0 ---------------------------------------------------------------------------------------
def _header_size(data: bytes) -> int:
    return struct.unpack_from("<i", data, len(AEDAT4_MAGIC))[0]


def test_aedat4_bad_header(tmp_path):
    good = aedat4_bytes(EV)
    path = tmp_path / "e.aedat4"
    path.write_bytes(b"#!AER-DAT3.1\r\n" + good[len(AEDAT4_MAGIC):])
    fails(path, "wrong magic|not an AEDAT 4.0 file")
    path.write_bytes(good[:len(AEDAT4_MAGIC) + 2])
    fails(path, "truncated AEDAT4 header")
    for size in (-5, 0, 1 << 30):
        path.write_bytes(good[:len(AEDAT4_MAGIC)] + struct.pack("<i", size) + good[len(AEDAT4_MAGIC) + 4:])
        fails(path, f"truncated or corrupt AEDAT4 header \\(size field {size}\\)")
    path.write_bytes(good.replace(b"</dv>", b"</dX>"))
    fails(path, "stream description is not valid XML")
    path.write_bytes(good.replace(b'name="0"', b'name="A"'))
    fails(path, "corrupt AEDAT4 stream description .*'A'")
    path.write_bytes(good.replace(b'>24</attr>', b'>2x</attr>'))
    fails(path, "sizeX and sizeY must be integers")
    path.write_bytes(good.replace(b">EVTS<", b">IMUS<"))
    fails(path, r"no event \(EVTS\) stream")
    head_end = len(AEDAT4_MAGIC) + 4 + _header_size(good)
    compression_at = len(AEDAT4_MAGIC) + 4 + good[len(AEDAT4_MAGIC) + 4:].index(struct.pack("<iq", 0, -1))
    path.write_bytes(good[:compression_at] + struct.pack("<i", 9) + good[compression_at + 4:])
    fails(path, "unknown AEDAT4 compression type 9")
    assert head_end < len(good)


def test_aedat4_bad_packets(tmp_path):
    good = aedat4_bytes(EV)
    first = len(AEDAT4_MAGIC) + 4 + _header_size(good)  # the first packet header: stream id, size
    path = tmp_path / "e.aedat4"
    path.write_bytes(good[:first + 5])
    fails(path, f"truncated packet header at byte {first}")
    for size in (-1, 1 << 30):
        path.write_bytes(good[:first + 4] + struct.pack("<i", size) + good[first + 8:])
        fails(path, f"truncated or corrupt packet at byte {first} \\(size {size}")
    path.write_bytes(good[:-10])
    fails(path, "truncated or corrupt packet")
    # The event count says more than the packet holds.
    count_at = first + 8 + good[first + 8:].index(struct.pack("<I", 16))
    path.write_bytes(good[:count_at] + struct.pack("<I", 5000) + good[count_at + 4:])
    fails(path, "shorter than its count 5000")
    lz4 = aedat4_bytes(EV, compression=1)
    path.write_bytes(lz4[:first + 8] + b"\xff" * 32 + lz4[first + 40:])
    fails(path, "does not decompress")
    path.write_bytes(aedat4_bytes(with_columns(x=np.full(len(EV), -3))))
    fails(path, r"\(x=-3, .* lies outside")
    path.write_bytes(aedat4_bytes(with_columns(t=EV.t[::-1].copy())))
    fails(path, "timestamps decrease")


# -- DSEC h5 -----------------------------------------------------------------------------------------
def test_dsec_h5_bad_input(tmp_path):
    path = tmp_path / "e.h5"
    write_events(path, EV)
    good = path.read_bytes()
    path.write_bytes(good[:len(good) // 2])
    fails(path, "not a readable HDF5 file|corrupt HDF5 file")
    path.write_bytes(b"not hdf5 at all")
    fails(path, "HDF5 suffix but no HDF5 signature")
    with h5py.File(path, "w") as f:
        f["events/x"] = EV.x
    fails(path, "not a DSEC event file: missing events/y, events/t, events/p")
    with h5py.File(path, "w") as f:
        for c, v in zip("xytp", EV.columns()):
            f[f"events/{c}"] = v[:-1] if c == "p" else v.astype(np.uint32 if c == "t" else v.dtype)
    fails(path, "differ in length")
    with h5py.File(path, "w") as f:
        for c, v in zip("xytp", EV.columns()):
            f[f"events/{c}"] = v.astype(np.uint32) if c == "t" else np.maximum(v, 0)
        f["ms_to_idx"] = np.array([0, 30, 10], np.uint64)
        f.attrs["width"], f.attrs["height"] = EV.width, EV.height
    fails(path, "ms_to_idx is corrupt")
    with h5py.File(path, "r+") as f:
        del f["ms_to_idx"]
        f["events/t"][:] = f["events/t"][:][::-1]
    fails(path, "timestamps decrease")
    with h5py.File(path, "r+") as f:
        f["events/t"][:] = np.sort(f["events/t"][:])
        f.attrs["width"] = 4
    fails(path, "lies outside the 4x16 sensor")


def test_dsec_empty_file_and_empty_windows_are_empty(tmp_path):
    path = tmp_path / "e.h5"
    write_events(path, EventStream.empty(EV.width, EV.height))
    empty = read_events(path)
    assert len(empty) == 0 and (empty.width, empty.height) == (EV.width, EV.height)
    write_events(path, EV)
    with DsecEventFile(path) as f:
        for a, b in [(0, 10), (EV.t[-1] + 1, EV.t[-1] + 10_000), (EV.t[5], EV.t[5])]:
            window = f.slice_time(int(a), int(b))
            assert len(window) == 0 and (window.width, window.height) == (EV.width, EV.height)
            voxel = make_representation("voxel", num_bins=5)(window)
            assert voxel.shape == (5, EV.height, EV.width) and bool((voxel == 0).all())


# -- MVSEC h5 ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("column,value,match", [
    (2, np.nan, r"row 3: t is nan \(not a finite number\)"),
    (0, np.inf, r"row 3: x is inf"),
    (1, 2.5, r"row 3: y=2.5 is not a pixel index"),
    (0, -1.0, r"row 3: x=-1.0 is not a pixel index"),
    (0, 400.0, r"\(x=400, .*lies outside the 346x260 sensor"),
    (2, 1e300, r"row 3: t=1e\+300 s is out of range"),
])
def test_mvsec_bad_values(tmp_path, column, value, match):
    path = tmp_path / "m.hdf5"
    mvsec_file(path, EV)
    with h5py.File(path, "r+") as f:
        f["davis/left/events"][3, column] = value
    fails(path, match)


def test_mvsec_bad_layout(tmp_path):
    path = tmp_path / "m.hdf5"
    with h5py.File(path, "w") as f:
        f["davis/left/events"] = np.zeros((5, 3))
    fails(path, r"must be N x 4 numbers \(x, y, t, p\), got float64 \(5, 3\)")
    mvsec_file(path, EV)
    fails(path, "no davis/right/events dataset", camera="right")
    with h5py.File(path, "r+") as f:
        f["davis/left/events"][:, 2] = f["davis/left/events"][:, 2][::-1]
    fails(path, "timestamps decrease")


# -- text and npz ------------------------------------------------------------------------------------
@pytest.mark.parametrize("text,match", [
    ("0.1 1 1 1\nnan 2 2 0\n", r"near line 2: t is nan"),
    ("0.1 1 1 1\n0.2 inf 2 0\n", r"near line 2: x is inf"),
    ("0.1 1 1 1\n0.2 1.5 2 0\n", r"x=1.5 is not a pixel index"),
    ("0.1 1 1 1\n0.2 1 2\n", "bad event line|expected 4 columns"),
    ("0.1 1 1 1\n0.2 one 2 0\n", "bad event line near line 1"),
    ("0.2 1 1 1\n0.1 2 2 0\n", "timestamps decrease at event 1"),
    ("1e20 1 1 1\n", "t=1e\\+20 s is out of range"),
    ("# width 2x height 3\n0.1 1 1 1\n", "bad size line"),
    ("# width 4 height 4\n0.1 9 1 1\n", r"\(x=9, y=1\) lies outside the 4x4 sensor"),
])
def test_text_bad_input(tmp_path, text, match):
    path = tmp_path / "e.txt"
    path.write_text(text)
    fails(path, match)


def test_text_and_npz_empty_files_are_empty(tmp_path):
    (tmp_path / "e.txt").write_text("# width 8 height 6\n")
    ev = read_events(tmp_path / "e.txt")
    assert len(ev) == 0 and (ev.width, ev.height) == (8, 6)
    (tmp_path / "zero.txt").write_bytes(b"")
    fails(tmp_path / "zero.txt", r"empty file: no events, and no size \(pass width and height\)")
    assert read_events(tmp_path / "zero.txt", width=8, height=6) == EventStream.empty(8, 6)
    write_events(tmp_path / "e.npz", EventStream.empty(8, 6))
    ev = read_events(tmp_path / "e.npz")
    assert len(ev) == 0 and (ev.width, ev.height) == (8, 6)


def _npz(path, **arrays):
    with open(path, "wb") as f:
        np.savez(f, **arrays)


@pytest.mark.parametrize("change,match", [
    ({"x": None}, r"npz lacks arrays \['x'\]"),
    ({"y": np.arange(3)}, "differ in length: 40, 3, 40, 40"),
    ({"x": np.zeros((40, 2))}, "'x' must be a 1-D number array"),
    ({"x": np.array(["a"] * 40)}, "'x' must be a 1-D number array, got <U1"),
    ({"x": np.array([object()] * 40, dtype=object)}, "not a readable npz file"),
    ({"t": np.where(np.arange(40) == 7, np.nan, EV.t.astype(float))}, r"event 7: t is nan"),
    ({"x": np.full(40, 70000)}, "x=70000 is not a pixel index"),
    ({"width": np.array([1, 2])}, "'width' must be an integer"),
    ({"width": np.array(0)}, "'width' must be an integer in \\[1, 65536\\]"),
    ({"t": EV.t[::-1].astype(np.uint64)}, "timestamps decrease"),
])
def test_npz_bad_input(tmp_path, change, match):
    arrays = {"x": EV.x, "y": EV.y, "t": EV.t, "p": EV.p, "width": EV.width, "height": EV.height, **change}
    path = tmp_path / "e.npz"
    _npz(path, **{k: v for k, v in arrays.items() if v is not None})
    fails(path, match)


def test_npz_corrupt_archive(tmp_path):
    path = tmp_path / "e.npz"
    write_events(path, EV)
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as z:
        info = z.getinfo("t.npy")
    name_len, extra_len = struct.unpack_from("<HH", data, info.header_offset + 26)  # the local header's
    data[info.header_offset + 30 + name_len + extra_len + info.compress_size // 2] ^= 0xFF  # inside t's data
    path.write_bytes(bytes(data))
    fails(path, "not a readable npz file")
    path.write_bytes(bytes(data[:len(data) // 2]))
    fails(path, "not a readable npz file")
    path.write_bytes(b"no zip here")
    fails(path, "has an .npz suffix but no zip signature")


# -- format detection and the CLI --------------------------------------------------------------------
def test_unknown_missing_and_folder_inputs(tmp_path):
    fails(tmp_path / "absent.h5", "file not found")
    (tmp_path / "e.xyz").write_bytes(b"1234")
    fails(tmp_path / "e.xyz", "unknown event file type '.xyz'")
    (tmp_path / "folder").mkdir()
    fails(tmp_path / "folder", "a folder, and not a ROS2 bag")


def test_cli_reports_bad_event_files_in_one_line(tmp_path, capsys):
    path = tmp_path / "e.raw"
    path.write_bytes(evt2_bytes(EV)[:-1])
    assert main(["events", "info", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(path) in err and "truncated EVT 2.0 data" in err


# -- depth PNGs --------------------------------------------------------------------------------------
def test_depth_png_bad_input(tmp_path):
    path = tmp_path / "d.png"
    cv2.imwrite(str(path), np.full((4, 5), 200, np.uint8))
    with pytest.raises(EventDCError, match="depth PNG must be 16-bit .*got uint8") as info:
        read_depth(path)
    assert str(path) in str(info.value)
    cv2.imwrite(str(path), np.full((4, 5, 3), 1000, np.uint16))
    with pytest.raises(EventDCError, match="must have one channel, got 3"):
        read_depth(path)
    write_depth(path, np.full((4, 5), 12.5))
    good = path.read_bytes()
    for bad in (good[:len(good) // 2], good[:8], b"", b"\x89PNG\r\n\x1a\n" + bytes(40)):
        path.write_bytes(bad)
        with pytest.raises(EventDCError, match="not a readable image") as info:
            read_depth(path)
        assert str(path) in str(info.value)
    with pytest.raises(EventDCError, match="file not found"):
        read_depth(tmp_path / "absent.png")
    with pytest.raises(EventDCError, match="depth must be H x W"):
        write_depth(path, np.ones((2, 3, 1)))


def test_depth_png_encodes_invalid_values_as_empty_and_clips(tmp_path):
    depth = np.array([[np.nan, np.inf, -np.inf, -2.0], [0.0, 1 / 256, 100.0, 1e9]])
    write_depth(tmp_path / "d.png", depth)
    back = read_depth(tmp_path / "d.png")
    assert back.tolist() == [[0, 0, 0, 0], [0, 1 / 256, 100.0, 65535 / 256]]  # far points clip, never wrap


# -- models: zero LiDAR points, zero events ----------------------------------------------------------
def _registered_models() -> list:
    """Every registered model at the size tests can afford (the -cpu variant where one exists)."""
    from eventdc.models import list_models

    names = list(list_models())
    big = {"eventdc", "eventdc-half", "eventdc-effb0"}  # eventdc-tiny and -quarter stand for them
    return [n for n in names if f"{n}-cpu" not in names and n not in big]


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _empty_batch(size: int = 64) -> dict:
    from eventdc.runtime.batch import synthetic_batch

    batch = synthetic_batch(size, size, batch=2)
    batch["sparse"].zero_()
    batch["events"].zero_()
    batch["gt"] = 5 + torch.rand(2, 1, size, size, generator=torch.Generator().manual_seed(1)) * 20
    return batch


@pytest.mark.parametrize("name", _registered_models())
def test_models_give_finite_depth_without_points_or_events(name):
    from eventdc.losses import build_loss
    from eventdc.models import build_model

    torch.manual_seed(0)
    model = build_model(name)
    batch = _empty_batch()
    model.eval()
    with torch.no_grad():
        pred = model(batch)["pred"]
    assert pred.shape == (2, 1, 64, 64) and torch.isfinite(pred).all()
    if any(p.requires_grad for p in model.parameters()):  # and training on such a frame stays finite
        model.train()
        total, terms = build_loss({"w_re": 1, "w_str": 1, "w_mot": 0.1})(model(batch), batch)
        assert all(torch.isfinite(v) for v in terms.values()), terms
        total.backward()
        assert all(torch.isfinite(p.grad).all() for p in model.parameters() if p.grad is not None)


def test_structure_loss_is_finite_on_the_smallest_accepted_input():
    from eventdc.losses import build_loss
    from eventdc.models import build_model

    torch.manual_seed(0)
    model = build_model("eventdc-tiny").train()
    batch = _empty_batch(32)
    _, terms = build_loss({"w_re": 1, "w_str": 1, "w_mot": 0.1})(model(batch), batch)
    assert torch.isfinite(terms["re"]) and torch.isfinite(terms["str"]), terms


# -- a dataset sample whose files disagree in size ---------------------------------------------------
@pytest.fixture
def toy_copy(tmp_path_factory, tmp_path):
    import shutil

    import trainkit

    base = trainkit.toy_dataset(tmp_path_factory.getbasetemp() / "trainkit_toy")
    shutil.copytree(base, tmp_path / "toy")
    root = tmp_path / "toy"
    seq = next(p for p in sorted(root.iterdir()) if (p / "events.h5").is_file())
    return root, seq


def test_dataset_refuses_a_motion_mask_of_another_size(toy_copy):
    from eventdc.datasets import build_dataset

    root, seq = toy_copy
    mask = seq / "motion" / "000000.png"
    cv2.imwrite(str(mask), np.zeros((10, 10), np.uint8))
    with pytest.raises(EventDCError, match="motion") as info:
        build_dataset("eventdc", root=str(root), split="train")[0]
    assert str(mask) in str(info.value)


def test_dataset_refuses_events_from_a_sensor_of_another_size(toy_copy):
    from eventdc.datasets import build_dataset

    root, seq = toy_copy
    with h5py.File(seq / "events.h5", "r+") as f:
        f.attrs["width"] = 128
    with pytest.raises(EventDCError, match="128") as info:
        build_dataset("eventdc", root=str(root), split="train")[0]
    assert "events.h5" in str(info.value)
