"""The command line as a whole: every subcommand, table-driven, refuses an unwritable output, an
output equal to one of its inputs, a NaN and a zero where a positive number is expected, each with
exit 2 and one line on stderr naming the path or the flag, leaving its inputs byte-identical. Plus
what every command shares: help on every flag, a fast ``--help``, overrides anywhere.

Inputs here are stand-ins (a checkpoint of random bytes, a dataset folder with only ``meta.yaml``):
every refusal must come before the command reads them.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from eventdc.cli import COMMANDS, build_parser, main, parse_args

NA = None  # the command has no such output or number (an explicit entry, so none is forgotten)


def _world(tmp: Path) -> dict[str, Path]:
    """Input files and folders of every kind a command reads, and a regular file to block a path."""
    rng = np.random.default_rng(0)
    w = {name: tmp / name for name in ("pred", "gt", "data", "weights", "raw", "dc", "dsec", "bag", "shard_a",
                                       "shard_b")}
    for folder in w.values():
        folder.mkdir()
    (w["data"] / "meta.yaml").write_text("name: stand-in\n")
    w["ckpt"] = tmp / "run.pt"
    w["ckpt"].write_bytes(rng.bytes(256))
    w["shipped"] = w["weights"] / "x.pt"
    w["shipped"].write_bytes(rng.bytes(64))
    w["events"] = tmp / "ev.h5"
    w["events"].write_bytes(rng.bytes(128))
    w["frames"] = tmp / "clip.npy"
    np.save(w["frames"], rng.random((3, 8, 8), dtype=np.float32))
    w["rig"] = tmp / "rig.yaml"
    w["rig"].write_text("preset: x\n")
    w["config"] = tmp / "c.yaml"
    w["config"].write_text(f"data:\n  root: {w['data']}\nout_dir: {tmp / 'run'}\n")
    w["blocker"] = tmp / "blocker"
    w["blocker"].write_text("a regular file: nothing can be created below it\n")
    return w


def _cases(w: dict[str, Path]) -> dict[str, dict]:
    """Per subcommand: its base argv, and argv additions with what the error must name, per kind."""
    B = w["blocker"] / "sub"
    s = str
    return {
        "metrics": dict(base=["metrics", "--pred", s(w["pred"]), "--gt", s(w["gt"])],
                        unwritable=(["--json", s(B / "m.json")], s(B / "m.json")),
                        equal=(["--json", s(w["pred"])], s(w["pred"])),
                        nan=(["--max-depth", "nan"], "--max-depth"), zero=(["--max-depth", "0"], "--max-depth")),
        "build rosbag": dict(base=["build", "rosbag", "--bag", s(w["bag"]), "--rig", s(w["rig"])],
                             unwritable=(["--out", s(B)], s(B)), equal=(["--out", s(w["bag"])], s(w["bag"])),
                             nan=(["--out", "o", "--max-samples", "nan"], "--max-samples"),
                             zero=(["--out", "o", "--max-samples", "0"], "--max-samples")),
        "build semisyn": dict(base=["build", "semisyn", "--kitti-raw", s(w["raw"]), "--kitti-dc", s(w["dc"])],
                              unwritable=(["--out", s(B)], s(B)),
                              equal=(["--out", s(w["raw"])], s(w["raw"])),
                              nan=(["--out", "o", "--max-px", "nan"], "--max-px"),
                              zero=(["--out", "o", "--max-px", "0"], "--max-px")),
        "build dsec": dict(base=["build", "dsec", "--root", s(w["dsec"])], unwritable=(["--out", s(B)], s(B)),
                           equal=(["--out", s(w["dsec"])], s(w["dsec"])),
                           nan=(["--out", "o", "--every", "nan"], "--every"),
                           zero=(["--out", "o", "--every", "0"], "--every")),
        "events info": dict(base=["events", "info", s(w["events"])], unwritable=NA, equal=NA, nan=NA, zero=NA),
        "events convert": dict(base=["events", "convert", s(w["events"])], unwritable=([s(B / "o.h5")], s(B / "o.h5")),
                               equal=([s(w["events"])], s(w["events"])), nan=NA, zero=NA),
        "events render": dict(base=["events", "render", s(w["events"])],
                              unwritable=(["--out", s(B / "o.png")], s(B / "o.png")),
                              equal=(["--out", s(w["events"])], s(w["events"])),
                              nan=(["--out", "o.png", "--window-ms", "nan"], "--window-ms"),
                              zero=(["--out", "o.png", "--window-ms", "0"], "--window-ms")),
        "events simulate": dict(base=["events", "simulate", "--frames", s(w["frames"])],
                                unwritable=(["--out", s(B / "o.h5")], s(B / "o.h5")),
                                equal=(["--out", s(w["frames"])], s(w["frames"])),
                                nan=(["--out", "o.h5", "--pos-threshold", "nan"], "--pos-threshold"),
                                zero=(["--out", "o.h5", "--pos-threshold", "0"], "--pos-threshold")),
        "demo": dict(base=["demo", "--weights-dir", s(w["weights"])], unwritable=(["--out", s(B)], s(B)),
                     equal=(["--out", s(w["weights"])], s(w["weights"])),
                     nan=(["--frames", "nan"], "--frames"), zero=(["--frames", "0"], "--frames")),
        "pretrained list": dict(base=["pretrained", "list"], unwritable=NA, equal=NA, nan=NA, zero=NA),
        "pretrained add": dict(base=["pretrained", "add", "x"],
                               unwritable=(["--from", s(w["ckpt"]), "--weights-dir", s(B)], s(B)),
                               equal=(["--from", s(w["shipped"]), "--weights-dir", s(w["weights"])], s(w["shipped"])),
                               nan=NA, zero=NA),
        "pretrained remove": dict(base=["pretrained", "remove", "x"], unwritable=(["--weights-dir", s(B)], s(B)),
                                  equal=NA, nan=NA, zero=NA),
        "train": dict(base=["train", "--config", s(w["config"])], unwritable=([f"out_dir={B}"], s(B)),
                      equal=([f"out_dir={w['data']}"], s(w["data"])),
                      nan=(["optim.lr=.nan"], "optim.lr"), zero=(["train.batch_size=0"], "train.batch_size")),
        "eval": dict(base=["eval", "--data", s(w["data"]), "--checkpoint", s(w["ckpt"])],
                     unwritable=(["--json", s(B / "m.json")], s(B / "m.json")),
                     equal=(["--json", s(w["ckpt"])], s(w["ckpt"])),
                     nan=(["--batch-size", "nan"], "--batch-size"), zero=(["--batch-size", "0"], "--batch-size")),
        "infer": dict(base=["infer", "--checkpoint", s(w["ckpt"]), "--sample", s(w["data"])],
                      unwritable=(["--out", s(B)], s(B)), equal=(["--out", s(w["data"])], s(w["data"])),
                      nan=(["--out", "o", "--timestamp-us", "nan"], "--timestamp-us"),
                      zero=(["--out", "o", "--window-us", "0", "0"], "--window-us")),
        "export": dict(base=["export", "--checkpoint", s(w["ckpt"]), "--data", s(w["data"])],
                       unwritable=(["--out", s(B / "m.onnx")], s(B / "m.onnx")),
                       equal=(["--out", s(w["ckpt"])], s(w["ckpt"])),
                       nan=(["--out", "m.onnx", "--runs", "nan"], "--runs"),
                       zero=(["--out", "m.onnx", "--runs", "0"], "--runs")),
        "bench latency": dict(base=["bench", "latency", "--model", "nearest"],
                              unwritable=(["--json", s(B / "b.json")], s(B / "b.json")), equal=NA,
                              nan=(["--runs", "nan"], "--runs"), zero=(["--runs", "0"], "--runs")),
        "synth": dict(base=["synth"], unwritable=(["--out", s(B)], s(B)), equal=NA,
                      nan=(["--out", "o", "--sequences", "nan"], "--sequences"),
                      zero=(["--out", "o", "--sequences", "0"], "--sequences")),
        "synth-merge": dict(base=["synth-merge", s(w["shard_a"]), s(w["shard_b"])],
                            unwritable=(["--out", s(B)], s(B)), equal=(["--out", s(w["shard_a"])], s(w["shard_a"])),
                            nan=NA, zero=NA),
        "synth-presets": dict(base=["synth-presets"], unwritable=NA, equal=NA, nan=NA, zero=NA),
    }


def _leaf_commands(parser: argparse.ArgumentParser, prefix: str = "") -> dict[str, argparse.ArgumentParser]:
    """``{"events render": parser, ...}`` for every command that runs something."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        return {prefix.strip(): parser}
    out = {}
    for name, child in subs[0].choices.items():
        out.update(_leaf_commands(child, f"{prefix}{name} "))
    return out


LEAVES = _leaf_commands(build_parser(COMMANDS))


def _snapshot(root: Path) -> dict[str, bytes | None]:
    return {str(p.relative_to(root)): (p.read_bytes() if p.is_file() else None) for p in sorted(root.rglob("*"))}


def test_the_table_covers_every_subcommand(tmp_path):
    assert set(_cases(_world(tmp_path))) == set(LEAVES)
    assert len(LEAVES) == 20


@pytest.mark.parametrize("kind", ["unwritable", "equal", "nan", "zero"])
def test_every_subcommand_refuses_in_one_line_and_leaves_its_inputs(kind, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # relative outputs ("o", "m.onnx") land here, and must not appear
    world = _world(tmp_path)
    checked = 0
    for command, case in _cases(world).items():
        if case[kind] is NA:
            continue
        extra, needle = case[kind]
        before = _snapshot(tmp_path)
        capsys.readouterr()
        assert main(case["base"] + extra) == 2, (command, kind)
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and err.startswith("error: "), (command, kind, err)
        assert needle in err, (command, kind, err)
        assert _snapshot(tmp_path) == before, (command, kind, "inputs changed or outputs appeared")
        checked += 1
    assert checked >= 13


def test_every_flag_has_help_and_every_help_names_real_commands(capsys):
    helps = {}
    for command, parser in LEAVES.items():
        for action in parser._actions:
            assert action.help and action.help != argparse.SUPPRESS, (command, action.dest)
        assert main(command.split() + ["--help"]) == 0 and "usage: eventdc" in capsys.readouterr().out
        helps[command] = " ".join([parser.description or ""] + [a.help for a in parser._actions])
        for named in re.findall(r"'eventdc ([a-z-]+)", helps[command]):
            assert named in COMMANDS, (command, named)  # e.g. no 'eventdc synth presets'
    assert "start of the first window, absolute time in µs" in helps["events render"]
    assert "synth-presets' lists the keys" in helps["synth"]


def test_version_and_help_need_no_heavy_module():
    code = ("import sys, io, contextlib; from eventdc.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()) as out:\n"
            "    assert main(['--help']) == 0 and main(['--version']) == 0\n"
            "heavy = sorted(m for m in ('torch', 'numba', 'cv2', 'numpy') if m in sys.modules)\n"
            "print(heavy, out.getvalue().splitlines()[-1])")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[] eventdc 0.1.0"


def test_overrides_anywhere_after_the_command(tmp_path, capsys):
    args = parse_args(["train", "--config", "C", "a=1", "--no-progress", "b=2"])
    assert args.overrides == ["a=1", "b=2"] and args.no_progress and args.config == "C"
    args = parse_args(["synth", "width=64", "--out", "o", "height=32", "--quiet"])
    assert args.overrides == ["width=64", "height=32"] and args.out == "o"
    assert main(["eval", "--data", "d", "--model", "nearest", "stray=1"]) == 2  # eval takes no overrides
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "unrecognized arguments: stray=1" in err
    assert main(["no-such-command"]) == 2 and "invalid choice" in capsys.readouterr().err
