"""Issue 21's failures, one by one: each bad input a new user tried now ends with exit 2 and one
``error: PATH-or-FLAG: problem`` line, leaves the inputs as they were, or works (real frame lists).
(test_cli.py has the table over every subcommand; this file pins the cases the issue names.)
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import trainkit
from conftest import shared_file
from eventdc.cli import main
from eventdc.errors import EventDCError
from eventdc.events import SimulatorConfig, read_events, write_events
from eventdc.events.frames import load_frames, read_frame_list
from eventdc.io import write_rgb, write_yaml


def _fails(capsys, argv, *needles) -> str:
    """``main(argv)`` exits 2 with one ``error:`` line holding every needle."""
    capsys.readouterr()
    assert main([str(a) for a in argv]) == 2, argv
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: "), err
    for needle in needles:
        assert str(needle) in err, err
    return err


@pytest.fixture
def files(tmp_path):
    ckpt = tmp_path / "run.pt"
    ckpt.write_bytes(b"PK\x03\x04 a stand-in checkpoint")
    clip = tmp_path / "clip.npy"
    np.save(clip, np.random.default_rng(0).random((3, 8, 8), dtype=np.float32))
    data = tmp_path / "D"
    data.mkdir()
    (data / "meta.yaml").write_text("name: d\n")
    blocker = tmp_path / "file"
    blocker.write_text("x")
    return {"ckpt": ckpt, "clip": clip, "data": data, "blocker": blocker}


def test_outputs_never_replace_the_inputs(files, capsys):
    ckpt, clip, data = files["ckpt"], files["clip"], files["data"]
    before = ckpt.read_bytes(), clip.read_bytes()
    _fails(capsys, ["export", "--checkpoint", ckpt, "--out", ckpt, "--data", data], ckpt, ".onnx")
    _fails(capsys, ["eval", "--data", data, "--checkpoint", ckpt, "--json", ckpt], ckpt, ".json")
    _fails(capsys, ["events", "simulate", "--frames", clip, "--out", clip], clip, ".h5")
    _fails(capsys, ["events", "simulate", "--frames", clip, "--out", clip.with_suffix(".txt")], "extension")
    _fails(capsys, ["eval", "--data", data, "--model", "nearest", "--save-pred", data / "pred"], "inside the folder of --data")
    assert (ckpt.read_bytes(), clip.read_bytes()) == before and sorted(p.name for p in data.iterdir()) == ["meta.yaml"]


def test_existing_checkpoints_and_recordings_need_force(files, tmp_path, capsys):
    import torch

    other = tmp_path / "other.onnx"
    torch.save({"weights": torch.zeros(2)}, other)  # a torch file by content, whatever its name
    _fails(capsys, ["export", "--checkpoint", "eventdc-tiny", "--out", other], other, "a checkpoint", "--force")
    ev = _event_file(tmp_path)
    h5 = tmp_path / "old.h5"
    h5.write_bytes(b"an older recording")
    _fails(capsys, ["events", "convert", ev, h5], h5, "an event recording", "--force")
    assert h5.read_bytes() == b"an older recording"
    assert main(["events", "convert", str(ev), str(h5), "--force", "--no-progress"]) == 0
    assert read_events(h5) == read_events(ev)


def _event_file(tmp_path):
    from test_fuzz import small_stream

    path = tmp_path / "ev.txt"
    write_events(path, small_stream())
    return path


def test_unwritable_outputs_are_one_line(files, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    clip, data, ckpt = files["clip"], files["data"], files["ckpt"]
    _fails(capsys, ["events", "simulate", "--frames", clip, "--out", "/proc/x/y.h5"], "/proc/x/y.h5", "--out")
    _fails(capsys, ["eval", "--data", data, "--model", "nearest", "--json", "/proc/x/m.json"], "/proc/x/m.json")
    _fails(capsys, ["metrics", "--pred", data, "--gt", data, "--json", "/proc/x/m.json"], "/proc/x/m.json")
    under = files["blocker"] / "out"
    _fails(capsys, ["train", f"data.root={data}", f"out_dir={under}"], under, "is a file, not a folder")
    _fails(capsys, ["infer", "--checkpoint", ckpt, "--sample", data, "--out", under], under)
    _fails(capsys, ["events", "convert", _event_file(tmp_path), under / "e.h5"], under / "e.h5")


def test_atomic_writes_and_the_last_resort_name_the_path(tmp_path, capsys, monkeypatch):
    from eventdc.io import write_text

    (tmp_path / "file").write_text("x")
    with pytest.raises(EventDCError, match="cannot write here"):
        write_text(tmp_path / "file" / "x.txt", "x")
    folder = tmp_path / "a folder"
    folder.mkdir()
    with pytest.raises(EventDCError, match="a folder"):
        write_text(folder, "x")

    def disk_full(args):
        raise OSError(28, "No space left on device", str(tmp_path / "x.h5"))
    import eventdc.synth.cli

    monkeypatch.setattr(eventdc.synth.cli, "_cmd_presets", disk_full)
    _fails(capsys, ["synth-presets"], tmp_path / "x.h5", "No space left on device")


def test_numbers_are_checked_when_parsed(files, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    data, ckpt = files["data"], files["ckpt"]
    ev = _event_file(tmp_path)
    _fails(capsys, ["events", "render", ev, "--window-ms", "nan", "--out", tmp_path / "r.png"], "--window-ms", "nan")
    _fails(capsys, ["eval", "--data", data, "--model", "nearest", "--batch-size", "0"], "--batch-size", ">= 1")
    _fails(capsys, ["train", f"data.root={data}", "train.batch_size=0"], "train.batch_size", ">= 1")
    _fails(capsys, ["train", f"data.root={data}", "optim.lr=.nan"], "optim.lr", "nan")
    _fails(capsys, ["bench", "latency", "--model", "nearest", "--runs", "0"], "--runs")
    _fails(capsys, ["events", "simulate", "--frames", files["clip"], "--out", tmp_path / "s.h5",
                    "--pos-threshold", "nan"], "--pos-threshold")
    cfg = tmp_path / "c.yaml"
    cfg.write_text("train:\n  steps: 0\n")
    _fails(capsys, ["train", "--config", cfg], cfg, "train.steps must be an integer >= 1, got 0")
    empty = tmp_path / "empty.pt"
    empty.write_bytes(b"")
    for argv in (["eval", "--data", data, "--checkpoint", empty], ["export", "--checkpoint", empty, "--out",
                 tmp_path / "m.onnx"], ["infer", "--checkpoint", empty, "--sample", data, "--out", tmp_path / "i"]):
        _fails(capsys, argv, empty, "not a readable checkpoint (an empty file)")
    assert not (tmp_path / "s.h5").exists() and not (tmp_path / "m.onnx").exists()


def test_the_simulator_config_refuses_nan():
    for field in ("pos_threshold", "neg_threshold", "log_eps", "sigma", "refractory_us"):
        with pytest.raises(EventDCError, match=field):
            SimulatorConfig(**{field: math.nan}).validate()


def test_bad_frames_are_one_line(tmp_path, capsys):
    folder = tmp_path / "frames"
    for i, (h, w) in enumerate([(8, 12), (8, 12), (9, 12)]):
        write_rgb(folder / f"{i:03d}.png", np.full((h, w, 3), 100, np.uint8))
    _fails(capsys, ["events", "simulate", "--frames", folder, "--out", tmp_path / "e.h5"],
           folder / "002.png", "12x9", "12x8", "000.png")
    noise = tmp_path / "noise.npy"
    noise.write_bytes(np.random.default_rng(1).bytes(512))
    _fails(capsys, ["events", "simulate", "--frames", noise, "--out", tmp_path / "e.h5"], noise, "not a .npy file")
    nan = tmp_path / "nan.npy"
    np.save(nan, np.full((2, 4, 4), np.nan, np.float32))
    _fails(capsys, ["events", "simulate", "--frames", nan, "--out", tmp_path / "e.h5"], nan, "NaN")
    assert not (tmp_path / "e.h5").exists()


def test_frame_lists_in_seconds_or_microseconds(tmp_path):
    folder = tmp_path / "seq" / "images"
    for i in range(3):
        write_rgb(folder / f"f{i}.png", np.full((4, 6, 3), 50 * i, np.uint8))
    ecd = tmp_path / "seq" / "images.txt"  # the Event Camera Dataset's form: seconds, paths from its folder
    ecd.write_text("# timestamp path\n0.000000000 images/f0.png\n0.038766001 images/f1.png\n1.5 images/f2.png\n")
    frames, stamps = load_frames(folder, ecd)
    assert stamps.tolist() == [0, 38766, 1_500_000] and frames.shape == (3, 4, 6)
    assert frames[2, 0, 0] == pytest.approx(100 / 255)
    plain = tmp_path / "us.txt"
    plain.write_text("10\n20\n35\n")  # plain µs, one per PNG in name order
    assert load_frames(folder, plain)[1].tolist() == [10, 20, 35]
    assert read_frame_list(plain, unit="ms")[0] == [10_000, 20_000, 35_000]
    back = tmp_path / "back.txt"
    back.write_text("0.1 images/f0.png\n0.1 images/f1.png\n")
    with pytest.raises(EventDCError) as info:
        read_frame_list(back)
    assert str(info.value).startswith(f"{back}: line 2: ") and "seconds" in str(info.value) and "µs" in str(info.value)
    bad = tmp_path / "bad.txt"
    bad.write_text("0 a.png\nsoon b.png\n")
    with pytest.raises(EventDCError, match=r"line 2: 'soon' is not a time in µs"):
        read_frame_list(bad)
    missing = tmp_path / "missing.txt"
    missing.write_text("0 nowhere.png\n")
    with pytest.raises(EventDCError, match="frame 'nowhere.png' not found"):
        load_frames(folder, missing)


@pytest.mark.realdata
def test_the_event_camera_datasets_own_frame_list(tmp_path, capsys):
    root = shared_file("slider_depth")
    lines = (root / "images.txt").read_text().split()
    frames, stamps = load_frames(root / "images", root / "images.txt")
    assert frames.shape == (87, 180, 240)
    assert stamps.tolist() == [round(float(t) * 1e6) for t in lines[0::2]]
    out = tmp_path / "slider.h5"
    assert main(["events", "simulate", "--frames", str(root / "images"), "--timestamps", str(root / "images.txt"),
                 "--out", str(out), "--no-progress"]) == 0
    events = read_events(out)
    assert (events.width, events.height) == (240, 180) and len(events) > 10_000
    assert stamps[0] < events.t[0] and events.t[-1] <= stamps[-1]


def test_train_logs_without_a_bar_takes_overrides_anywhere_and_keeps_old_checkpoints(tmp_path, capsys):
    data = trainkit.toy_dataset(tmp_path / "toy")
    cfg = tmp_path / "cfg.yaml"
    write_yaml(cfg, {"imports": ["trainkit"], "model": {"name": trainkit.TEST_MODEL}, "out_dir": str(tmp_path / "run"),
                     "data": {"root": str(data), "crop": [32, 32]}, "val": {"max_samples": 1},
                     "train": {"batch_size": 2, "ckpt_every": 2, "val_every": 2, "image_every": 100}})
    argv = ["train", "--config", str(cfg), "train.steps=4", "--no-progress", "train.log_every=2"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "step 2/4: loss" in out and "step 4/4: loss" in out and "step 2: val all rmse_mm" in out
    last = tmp_path / "run" / "checkpoints" / "last.pt"
    kept = last.read_bytes()
    _fails(capsys, argv, last, "already holds a checkpoint", "--resume", "--force")
    assert last.read_bytes() == kept
    assert main(argv + ["--resume"]) == 0  # already finished: nothing to do
    assert main(argv + ["--force", "seed=1"]) == 0 and last.read_bytes() != kept


def test_the_config_schema_types_every_key_and_converts():
    from eventdc.config import DEFAULTS, FREE_FORM, SCHEMA, load_config

    def leaves(node, prefix=""):
        for key, value in node.items():
            dotted = prefix + key
            if isinstance(value, dict) and dotted not in FREE_FORM:
                yield from leaves(value, dotted + ".")
            elif dotted not in FREE_FORM:
                yield dotted
    assert set(leaves(DEFAULTS)) == set(SCHEMA)
    cfg = load_config(None, ["optim.lr=1", "train.steps=2e3", "data.crop=[64, 128]"])
    assert cfg["optim"]["lr"] == 1.0 and isinstance(cfg["optim"]["lr"], float)
    assert cfg["train"]["steps"] == 2000 and isinstance(cfg["train"]["steps"], int)
    for bad, message in [("train.steps=2.5", "train.steps must be an integer"), ("train.amp=1", "true or false"),
                         ("optim.betas=[0.9, 1.0]", r"optim.betas\[1\] must be a finite number in \[0, 1\)"),
                         ("data.crop=[0, 64]", r"data.crop\[0\]"), ("val.max_depth=inf", "val.max_depth"),
                         ("schedule.warmup_fraction=1.5", "warmup_fraction")]:
        with pytest.raises(EventDCError, match=message):
            load_config(None, [bad])


def test_outputs_probed_by_several_processes_at_once(tmp_path):
    """torchrun's ranks and `synth --shard` jobs check one new output folder at the same moment: each
    probe creates the folder and removes it again, so the others must neither fail when it appears
    under them nor when it vanishes."""
    import threading

    from eventdc.io import check_output

    errors = []
    for round_index in range(60):
        out = tmp_path / f"run{round_index}" / "out"
        barrier = threading.Barrier(4)

        def probe():
            barrier.wait()
            try:
                check_output(out, "out_dir", folder=True, protect=False)
            except EventDCError as exc:
                errors.append(str(exc))

        threads = [threading.Thread(target=probe) for _ in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    assert errors == []
    alone = tmp_path / "alone" / "out"
    check_output(alone, "out_dir", folder=True, protect=False)
    assert not (tmp_path / "alone").exists()  # a probe on its own leaves nothing behind
