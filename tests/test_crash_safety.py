"""Crash safety: ``python -m eventdc train`` and ``python -m eventdc synth`` are SIGKILLed mid-run,
then resumed; the finished outputs equal an uninterrupted run's (weights tensor for tensor, dataset
files byte for byte), and no partial file is ever taken for a complete one.

Two kinds of kill:
* from outside, at whatever moment the process has reached once its first output exists;
* from inside, at an exact point: a ``sitecustomize`` hook (written for the child process only)
  wraps ``os.replace`` and, at the n-th rename onto a chosen file, cuts the finished temporary
  file to half its size (a write that got half way) and SIGKILLs its own process before the
  rename. Chains of such kills hit the phases of a run one after another.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

import trainkit
from trainkit import one_thread  # noqa: F401  (autouse)
from eventdc.checkpoint import load_checkpoint
from eventdc.cli import main
from eventdc.errors import EventDCError
from eventdc.io import write_yaml

TESTS = Path(__file__).resolve().parent
SYNTH_OVERRIDES = ["width=64", "height=32", "lidar_columns=512", "max_renders=12"]
SYNTH_ARGS = ["--sequences", "2", "--frames-per-seq", "2", "--seed", "0", "--quiet", *SYNTH_OVERRIDES]

KILL_HOOK = '''
import os, signal
_target, _, _nth = os.environ.get("EVENTDC_KILL_AT", "").rpartition(":")
if _target:
    _seen = [0]
    _replace = os.replace

    def _replace_or_die(src, dst, *args, **kwargs):
        if os.fspath(dst).endswith(_target):
            _seen[0] += 1
            if _seen[0] == int(_nth):
                with open(src, "r+b") as f:  # the write got half way ...
                    f.truncate(os.path.getsize(src) // 2)
                os.kill(os.getpid(), signal.SIGKILL)  # ... when the process was killed
        return _replace(src, dst, *args, **kwargs)

    os.replace = _replace_or_die
'''


@pytest.fixture(scope="module")
def hook_dir(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("kill_hook")
    (folder / "sitecustomize.py").write_text(KILL_HOOK)
    return folder


def _env(hook_dir: Path, kill_at: str | None) -> dict:
    env = dict(os.environ, OMP_NUM_THREADS="1",
               PYTHONPATH=os.pathsep.join([str(hook_dir), str(TESTS), os.environ.get("PYTHONPATH", "")]))
    env.pop("EVENTDC_KILL_AT", None)
    if kill_at:
        env["EVENTDC_KILL_AT"] = kill_at
    return env


def eventdc(args: list[str], hook_dir: Path, kill_at: str | None = None, cwd: Path | None = None):
    """Run ``python -m eventdc ARGS``; with ``kill_at`` ("file:n") it must die by SIGKILL there."""
    run = subprocess.run([sys.executable, "-m", "eventdc", *args], env=_env(hook_dir, kill_at), cwd=cwd,
                         capture_output=True, text=True, timeout=240)
    expected = -signal.SIGKILL if kill_at else 0
    assert run.returncode == expected, (kill_at, run.returncode, run.stderr[-3000:])
    return run


def kill_when(args: list[str], hook_dir: Path, ready, log: Path, delay_s: float = 0.0,
              timeout_s: float = 120.0) -> None:
    """Start ``python -m eventdc ARGS``, SIGKILL it ``delay_s`` after ``ready()`` is first true."""
    with open(log, "w") as err:  # a file, not a pipe: a full pipe would block the child
        proc = subprocess.Popen([sys.executable, "-m", "eventdc", *args], env=_env(hook_dir, None),
                                stdout=subprocess.DEVNULL, stderr=err)
    try:
        deadline = time.monotonic() + timeout_s
        while not ready():
            assert proc.poll() is None, f"exited ({proc.returncode}) before the kill: {log.read_text()[-2000:]}"
            assert time.monotonic() < deadline, "never got ready"
            time.sleep(0.005)
        time.sleep(delay_s)
        assert proc.poll() is None, "finished before the kill; make the run longer"
        proc.send_signal(signal.SIGKILL)
        assert proc.wait(timeout=30) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def visible_files(root: Path) -> list[Path]:
    """Files a reader would look at: not the hidden temporaries of atomic writes."""
    return [p for p in sorted(root.rglob("*")) if p.is_file() and not p.name.startswith(".")]


def temporaries(root: Path) -> list[Path]:
    return [p for p in sorted(root.rglob(".*.tmp*")) if p.is_file()]


# -- train -------------------------------------------------------------------------------------------
TRAIN = {"train.steps": 8, "train.ckpt_every": 1, "train.val_every": 4, "train.image_every": 100,
         "train.ema_decay": 0.9, "model.overrides": "{batch_norm: true}"}


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    return trainkit.toy_dataset(tmp_path_factory.getbasetemp() / "trainkit_toy")


@pytest.fixture(scope="module")
def straight(toy, tmp_path_factory) -> Path:
    """An uninterrupted run (in this process) of the config the killed runs use."""
    from eventdc.train import Trainer

    out = tmp_path_factory.mktemp("straight") / "run"
    Trainer(trainkit.tiny_config(toy, out, **TRAIN), progress=False).run()
    return out


def train_config(toy: Path, out: Path, **extra) -> Path:
    path = out.parent / f"{out.name}.yaml"
    write_yaml(path, trainkit.tiny_config(toy, out, **{**TRAIN, **extra}))
    return path


def assert_checkpoints_complete(out: Path, steps: int) -> int:
    """Every visible checkpoint loads in full; returns the step of last.pt (0 if none yet)."""
    ckpts = out / "checkpoints"
    for path in visible_files(ckpts) if ckpts.is_dir() else []:
        load_checkpoint(path)  # raises on a partial file
    last = ckpts / "last.pt"
    step = load_checkpoint(last)["step"] if last.is_file() else 0
    assert step < steps, "the run was meant to be killed before the end"
    return step


def assert_same_training(run: Path, straight: Path) -> None:
    a, b = (load_checkpoint(p / "checkpoints" / "last.pt") for p in (straight, run))
    assert a["step"] == b["step"]
    for key in ("model", "ema"):
        assert set(a[key]) == set(b[key])
        for name, value in a[key].items():
            assert torch.equal(value, b[key][name]), (key, name)
    moments = lambda s: [v["exp_avg"] for v in s["optimizer"]["state"].values()]  # noqa: E731
    assert all(torch.equal(x, y) for x, y in zip(moments(a), moments(b)))
    assert a["history"] == b["history"] and a["best"] == b["best"]
    best_a, best_b = (load_checkpoint(p / "checkpoints" / "best.pt") for p in (straight, run))
    assert all(torch.equal(v, best_b["model"][k]) for k, v in best_a["model"].items())
    assert (run / "val_history.json").read_text() == (straight / "val_history.json").read_text()


def test_train_killed_from_outside_resumes_to_the_same_weights(toy, hook_dir, tmp_path):
    from eventdc.train import Trainer

    long = {"train.steps": 30, "train.val_every": 10}  # long enough to be still running at the kill
    ref = tmp_path / "straight"
    Trainer(trainkit.tiny_config(toy, ref, **{**TRAIN, **long}), progress=False).run()
    out = tmp_path / "run"
    cfg = train_config(toy, out, **long)
    kill_when(["train", "--no-progress", "--config", str(cfg)], hook_dir,
              ready=lambda: (out / "checkpoints" / "last.pt").is_file(), log=tmp_path / "train.log", delay_s=0.05)
    assert_checkpoints_complete(out, 30)
    assert main(["train", "--no-progress", "--resume", "--config", str(cfg)]) == 0
    assert_same_training(out, ref)


@pytest.fixture(scope="module")
def killed_train_run(toy, hook_dir, tmp_path_factory) -> Path:
    """The run of ``straight``'s config, killed twice mid-write, resumed each time, finished."""
    out = tmp_path_factory.mktemp("killed_train") / "run"
    args = ["train", "--no-progress", "--resume", "--config", str(train_config(toy, out))]
    # 1: while writing last.pt at step 3 (last.pt stays at step 2); 2: writing best.pt at the step-4
    # validation (last.pt is at step 3).
    for kill_at in ("last.pt:3", "best.pt:1"):
        eventdc(args, hook_dir, kill_at=kill_at, cwd=out.parent)
        assert_checkpoints_complete(out, TRAIN["train.steps"])
        assert temporaries(out), "the hook should have left a half-written temporary file"
    assert load_checkpoint(out / "checkpoints" / "last.pt")["step"] == 3
    assert main(args) == 0  # the last resume in this process: one interpreter start less
    return out


def test_train_killed_mid_write_again_and_again_resumes_to_the_same_outputs(killed_train_run, straight):
    assert_same_training(killed_train_run, straight)


def test_tensorboard_logs_each_step_once_after_kills(killed_train_run, straight):
    """The resumed run's TensorBoard curves hold each step once, like the uninterrupted run's."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    steps = lambda run: [e.step for e in EventAccumulator(str(run / "tb")).Reload().Scalars("train/loss")]  # noqa: E731
    assert steps(straight) == list(range(1, TRAIN["train.steps"] + 1))
    assert steps(killed_train_run) == steps(straight)


# -- synth -------------------------------------------------------------------------------------------
def tree_bytes(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in visible_files(root)}


@pytest.fixture(scope="module")
def synth_reference(tmp_path_factory) -> Path:
    from eventdc.synth.dataset import generate_dataset

    out = tmp_path_factory.mktemp("synth_ref") / "ref"
    generate_dataset(out, "fullsyn-cpu", SYNTH_OVERRIDES, 2, 2, 0, progress=False)
    return out


def assert_partial_dataset_is_sound(out: Path, reference: Path) -> None:
    """After a kill: no meta.yaml (not finished, so no loader takes it), and every visible file is
    complete - equal to the reference's, a prefix of its timestamps, or a loadable event part."""
    from eventdc.datasets.layout import EventDCLayout

    assert not (out / "meta.yaml").exists()
    with pytest.raises(EventDCError):
        EventDCLayout(out)
    ref = tree_bytes(reference)
    for path in visible_files(out):
        rel = str(path.relative_to(out))
        data = path.read_bytes()
        if path.name == "timestamps.txt":
            assert ref[rel].startswith(data) and data.endswith(b"\n"), rel
        elif path.parent.name == ".events":
            part = np.load(path)
            assert part.ndim == 2 and part.shape[0] == 4, rel
        else:
            assert data == ref[rel], f"{rel} differs from the uninterrupted run's"


def test_synth_killed_from_outside_resumes_to_the_same_bytes(synth_reference, hook_dir, tmp_path):
    from eventdc.synth.dataset import generate_dataset

    out = tmp_path / "killed"
    kill_when(["synth", "--out", str(out), *SYNTH_ARGS], hook_dir,
              ready=lambda: (out / "seq_00000" / "rgb" / "000000.png").is_file(), log=tmp_path / "synth.log")
    assert_partial_dataset_is_sound(out, synth_reference)
    counts = generate_dataset(out, "fullsyn-cpu", SYNTH_OVERRIDES, 2, 2, 0, progress=False)
    assert counts["finished"] == 1 and counts["written"] >= 1
    assert tree_bytes(out) == tree_bytes(synth_reference)


def test_synth_killed_mid_write_again_and_again_resumes_to_the_same_bytes(synth_reference, hook_dir, tmp_path):
    out = tmp_path / "killed"
    args = ["synth", "--out", str(out), *SYNTH_ARGS]
    # 1: after a sample's events part and PNGs, while recording it in timestamps.txt (the resume must
    # keep the first sample's line and redo the second sample); 2: while writing the sequence's
    # events.h5 from its parts; 3: while writing the splits, before meta.yaml.
    for kill_at in ("seq_00000/timestamps.txt:2", "seq_00000/events.h5:1", "splits/val.txt:1"):
        eventdc(args, hook_dir, kill_at=kill_at)
        assert_partial_dataset_is_sound(out, synth_reference)
        assert temporaries(out), "the hook should have left a half-written temporary file"
    assert main(args) == 0  # the last resume in this process: one interpreter start less
    assert tree_bytes(out) == tree_bytes(synth_reference)


# -- atomic writes -----------------------------------------------------------------------------------
def test_atomic_writes_get_the_usual_permissions(tmp_path):
    """A temporary file is created private (0600); the finished file must be readable as any file
    the user writes (umask applies), or a dataset written on a shared machine is unreadable."""
    from eventdc.io import write_text

    umask = os.umask(0)
    os.umask(umask)
    write_text(tmp_path / "a.txt", "x")
    assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o666 & ~umask


def test_stale_temporary_files_are_removed_on_resume(tmp_path):
    """A SIGKILL leaves atomic_path's hidden temporary file behind. Resuming a synth dataset deletes
    the ones not touched for an hour and keeps everything else, including younger temporary files
    (a writer may still be running) and names that only look similar."""
    import re

    from eventdc.io import STALE_TEMP_S, atomic_path, remove_stale_temps

    out = tmp_path / "data"
    assert main(["synth", "--out", str(out), *SYNTH_ARGS]) == 0
    sequence = next(out.glob("seq_*")) / "rgb"
    with atomic_path(sequence / "x.png") as live:  # the kind of name a killed writer leaves
        stale = live.with_name(re.sub(r"\.[a-z0-9_]{8}\.tmp", ".k1ll3d_0.tmp", live.name))
    (sequence / "x.png").unlink()
    stale.write_bytes(b"half a png")
    young = stale.with_name(".000001.png.y0ung_00.tmp.png")
    young.write_bytes(b"being written")
    lookalikes = [sequence / ".gitkeep", sequence / ".000002.png.tmp", sequence / "000003.abcdefgh.tmp"]
    for path in lookalikes:
        path.write_bytes(b"keep")
    old = time.time() - STALE_TEMP_S - 60
    for path in [stale, *lookalikes]:
        os.utime(path, (old, old))
    files_before = sorted(p.relative_to(out) for p in out.rglob("*") if p != stale)

    assert main(["synth", "--out", str(out), *SYNTH_ARGS]) == 0  # the resume: nothing left to render
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == files_before
    assert remove_stale_temps(out, max_age_s=0) == 1 and not young.exists()
    assert remove_stale_temps(tmp_path / "missing") == 0
