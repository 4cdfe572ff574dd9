"""Shipped weights: slim checkpoints, the index, load_pretrained, `--checkpoint NAME`, and the real shipped set."""

import hashlib
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import torch

import trainkit
from trainkit import one_thread  # noqa: F401  (autouse)
from eventdc import pretrained
from eventdc.runtime.batch import synthetic_batch
from eventdc.checkpoint import (TRAINING_STATE_KEYS, load_checkpoint, model_from_checkpoint, save_checkpoint,
                                slim_checkpoint)
from eventdc.cli import main
from eventdc.errors import EventDCError
from eventdc.pretrained import list_pretrained, load_pretrained, resolve_checkpoint
from eventdc.runtime.batch import event_channels_of, predict

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    return tmp_path_factory.getbasetemp()


@pytest.fixture
def weights(tmp_path, monkeypatch):
    """An empty weights folder that every default lookup (EVENTDC_WEIGHTS_DIR) uses."""
    folder = tmp_path / "weights"
    monkeypatch.setenv(pretrained.WEIGHTS_ENV, str(folder))
    return folder


def _batch(state, size=64, seed=0):
    return synthetic_batch(size, size, event_channels_of(state), seed=seed)


def _outputs(model, state):
    return predict(model, _batch(state))


def test_slim_checkpoint_drops_the_training_state_and_keeps_the_model(base, tmp_path):
    src = trainkit.tiny_checkpoint(base, trainkit.TINY)
    full = load_checkpoint(src)
    assert all(k in full for k in ("optimizer", "scheduler", "rng"))  # last.pt: resumable
    slim = slim_checkpoint(src, tmp_path / "slim.pt")
    reread = load_checkpoint(tmp_path / "slim.pt")
    assert not any(k in reread for k in TRAINING_STATE_KEYS)
    for k in ("config", "model_spec", "step", "event_channels", "event_window_us", "version"):
        assert reread[k] == full[k], k
    assert slim.keys() | {"path", "format"} == reread.keys()
    assert (tmp_path / "slim.pt").stat().st_size < 0.6 * src.stat().st_size  # Adam moments are 2x the weights
    torch.testing.assert_close(_outputs(model_from_checkpoint(reread), full),
                               _outputs(model_from_checkpoint(full), full), rtol=0, atol=0)


def test_add_list_load_round_trip(base, weights, tmp_path, capsys):
    src = trainkit.tiny_checkpoint(base, trainkit.TINY)
    metrics = {"all": {"rmse_mm": 1234.5, "mae_mm": 1.0, "num_images": 2},
               "dynamic": {"rmse_mm": 2345.6, "mae_mm": 2.0, "num_images": 2}, "depth_0_10m": {"rmse_mm": 1.0}}
    (tmp_path / "test.json").write_text(json.dumps(metrics))
    assert list_pretrained() == []
    assert main(["pretrained", "add", "tiny-test", "--from", str(src), "--notes", "2 steps on the toy scene",
                 "--command", "eventdc train ...", "--metrics", str(tmp_path / "test.json")]) == 0
    assert list_pretrained() == ["tiny-test"]
    entry = pretrained.read_index()["tiny-test"]
    path = weights / entry["file"]
    assert entry["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert entry["size_bytes"] == path.stat().st_size
    assert entry["model"] == trainkit.TINY and entry["demo"] is True and entry["notes"] == "2 steps on the toy scene"
    assert entry["params"] == sum(p.numel() for p in load_pretrained("tiny-test").parameters())
    assert entry["trained"]["command"] == "eventdc train ..." and entry["trained"]["steps"] == 2
    assert entry["test_metrics"]["all"]["rmse_mm"] == 1234.5 and "depth_0_10m" not in entry["test_metrics"]
    assert sorted(p.name for p in weights.iterdir()) == ["index.yaml", "tiny-test.pt"]  # no staging or lock file

    state = load_checkpoint(src)
    model = load_pretrained("tiny-test")
    assert not model.training
    torch.testing.assert_close(_outputs(model, state), _outputs(model_from_checkpoint(state), state), rtol=0, atol=0)

    capsys.readouterr()
    assert main(["pretrained", "list"]) == 0
    table = capsys.readouterr().out
    assert "| tiny-test | eventdc-tiny |" in table and "| 1234.5 | 2345.6 |" in table


def test_ema_weights_by_default_and_raw_on_request(base, weights, tmp_path):
    state = load_checkpoint(trainkit.tiny_checkpoint(base, trainkit.TINY))
    state["ema"] = {k: v + 0.01 if v.is_floating_point() else v for k, v in state["model"].items()}
    save_checkpoint(tmp_path / "ema.pt", {k: v for k, v in state.items() if k not in ("path", "format")})
    pretrained.add_pretrained("with-ema", tmp_path / "ema.pt")
    with_ema = load_checkpoint(tmp_path / "ema.pt")
    torch.testing.assert_close(_outputs(load_pretrained("with-ema"), state),
                               _outputs(model_from_checkpoint(with_ema, use_ema=True), state), rtol=0, atol=0)
    torch.testing.assert_close(_outputs(load_pretrained("with-ema", use_ema=False), state),
                               _outputs(model_from_checkpoint(with_ema, use_ema=False), state), rtol=0, atol=0)
    assert not torch.equal(_outputs(load_pretrained("with-ema"), state),
                           _outputs(load_pretrained("with-ema", use_ema=False), state))


def test_a_changed_truncated_or_missing_file_is_refused(base, weights, capsys):
    pretrained.add_pretrained("tiny-test", trainkit.tiny_checkpoint(base))
    path = weights / "tiny-test.pt"
    good = path.read_bytes()
    flipped = bytearray(good)
    flipped[len(good) // 2] ^= 0xFF
    cases = [(bytes(flipped), "does not match the index"), (good[:-10], "the index says"), (None, "file missing")]
    for content, message in cases:
        if content is None:
            path.unlink()
        else:
            path.write_bytes(content)
        with pytest.raises(EventDCError, match=message) as err:
            load_pretrained("tiny-test")
        assert str(path) in str(err.value)
        capsys.readouterr()
        assert main(["eval", "--data", str(trainkit.toy_dataset(base / "trainkit_toy")),
                     "--checkpoint", "tiny-test"]) == 2  # the CLI resolves names through the same check
        line = capsys.readouterr().err.strip()
        assert message in line and str(path) in line and "\n" not in line


def test_unknown_names_name_the_index_and_close_matches(base, weights):
    pretrained.add_pretrained("tiny-test", trainkit.tiny_checkpoint(base))
    with pytest.raises(EventDCError, match=r"unknown pretrained weights 'tiny-tset' \(did you mean tiny-test\?") as err:
        load_pretrained("tiny-tset")
    assert str(weights / "index.yaml") in str(err.value)
    with pytest.raises(EventDCError, match="neither a checkpoint file nor the name of shipped pretrained weights "
                                           r"\(shipped: tiny-test\)"):
        resolve_checkpoint("no-such-thing")
    shutil.rmtree(weights)
    with pytest.raises(EventDCError, match="no pretrained weights are shipped"):
        resolve_checkpoint("tiny-test")


def test_an_existing_file_wins_over_a_name(base, weights, tmp_path, monkeypatch):
    pretrained.add_pretrained("tiny-test", trainkit.tiny_checkpoint(base))
    monkeypatch.chdir(tmp_path)
    assert resolve_checkpoint("tiny-test") == weights / "tiny-test.pt"
    shutil.copy(trainkit.tiny_checkpoint(base, trainkit.TINY), tmp_path / "tiny-test")
    assert resolve_checkpoint("tiny-test") == Path("tiny-test")


def test_checkpoint_names_work_in_eval_infer_and_export(base, weights, tmp_path):
    ckpt = trainkit.tiny_checkpoint(base)
    data = trainkit.toy_dataset(base / "trainkit_toy")
    pretrained.add_pretrained("net", ckpt)
    for ref, tag in ((str(ckpt), "path"), ("net", "name")):
        assert main(["eval", "--data", str(data), "--checkpoint", ref, "--json", str(tmp_path / f"{tag}.json")]) == 0
        assert main(["infer", "--checkpoint", ref, "--sample", str(data), "--out", str(tmp_path / f"infer_{tag}")]) == 0
    assert json.loads((tmp_path / "path.json").read_text()) == json.loads((tmp_path / "name.json").read_text())
    by_path, by_name = (sorted((tmp_path / f"infer_{t}" / "depth").rglob("*.png")) for t in ("path", "name"))
    assert len(by_path) == len(by_name) > 0
    assert all(a.read_bytes() == b.read_bytes() for a, b in zip(by_path, by_name))
    assert main(["export", "--checkpoint", "net", "--data", str(data), "--out", str(tmp_path / "net.onnx"),
                 "--runs", "1", "--warmup", "0"]) == 0
    assert (tmp_path / "net.onnx").stat().st_size > 0


def test_add_refuses_duplicates_bad_names_and_the_size_cap(base, weights, monkeypatch):
    ckpt = trainkit.tiny_checkpoint(base)
    pretrained.add_pretrained("net", ckpt, notes="first")
    with pytest.raises(EventDCError, match="already exist"):
        pretrained.add_pretrained("net", ckpt)
    pretrained.add_pretrained("net", ckpt, notes="second", replace=True)
    assert pretrained.read_index()["net"]["notes"] == "second"
    with pytest.raises(EventDCError, match="use lower case"):
        pretrained.add_pretrained("Net/1", ckpt)
    with pytest.raises(EventDCError, match="not an eventdc checkpoint|not a readable checkpoint"):
        pretrained.add_pretrained("bad", pretrained.index_path())
    size = (weights / "net.pt").stat().st_size
    monkeypatch.setattr(pretrained, "MAX_TOTAL_BYTES", int(1.5 * size))
    with pytest.raises(EventDCError, match="MB cap"):
        pretrained.add_pretrained("net2", ckpt)
    pretrained.add_pretrained("net", ckpt, replace=True)  # replacing does not count the old file twice
    assert list_pretrained() == ["net"]
    assert sorted(p.name for p in weights.iterdir()) == ["index.yaml", "net.pt"]
    assert main(["pretrained", "remove", "net"]) == 0
    assert list_pretrained() == [] and sorted(p.name for p in weights.iterdir()) == ["index.yaml"]


def test_a_malformed_index_is_refused_by_name(weights):
    weights.mkdir()
    (weights / "index.yaml").write_text("format: eventdc-weights-index\nversion: 1\nweights: {a: {file: a.pt}}\n")
    with pytest.raises(EventDCError, match="entry 'a' lacks model, sha256, size_bytes"):
        list_pretrained()
    (weights / "index.yaml").write_text("weights: {}\n")
    with pytest.raises(EventDCError, match="not a weights index"):
        list_pretrained()


# -- the real shipped set -----------------------------------------------------------------------
@pytest.fixture
def shipped(monkeypatch):
    monkeypatch.delenv(pretrained.WEIGHTS_ENV, raising=False)
    return pretrained.weights_folder()


def test_the_shipped_folder_is_the_package_one_with_an_index(shipped):
    assert shipped == REPO / "src" / "eventdc" / "weights"
    assert (shipped / "index.yaml").is_file()  # an empty index is still an index
    listed = {e["file"] for e in pretrained.read_index().values()}
    stray = sorted(p.name for p in shipped.iterdir() if p.is_file() and p.name != "index.yaml" and p.name not in listed)
    assert stray == [], f"files in {shipped} that the index does not list"


def test_the_shipped_files_total_at_most_20_mb(shipped):
    total = sum(p.stat().st_size for p in shipped.rglob("*") if p.is_file())
    assert total <= 20_000_000, f"{total / 1e6:.2f} MB shipped"


def test_every_shipped_entry_matches_its_hash_loads_and_predicts(shipped):
    for name, entry in pretrained.read_index().items():
        path = pretrained.pretrained_path(name)  # exists, size and sha256 as in the index
        assert hashlib.sha256(path.read_bytes()).hexdigest() == entry["sha256"]
        state = load_checkpoint(path)
        assert not any(k in state for k in TRAINING_STATE_KEYS), f"{name}: ship slim checkpoints"
        model = load_pretrained(name)
        assert not model.training and model.eventdc_spec["name"] == entry["model"]
        if "params" in entry:
            assert sum(p.numel() for p in model.parameters()) == entry["params"], name
        multiple = int(getattr(model, "size_multiple", 32))
        pred = predict(model, _batch(state, size=max(64, multiple)))
        assert pred.shape[-2:] == (max(64, multiple),) * 2 and torch.isfinite(pred).all(), name


def test_shipped_weights_are_tracked_and_packaged():
    if not (REPO / ".git").exists() or shutil.which("git") is None:
        pytest.skip("not a git checkout")
    ignored = subprocess.run(["git", "check-ignore", "-q", "src/eventdc/weights/some-model.pt"], cwd=REPO)
    assert ignored.returncode == 1, ".gitignore hides src/eventdc/weights/*.pt"
    text = (REPO / "pyproject.toml").read_text()
    assert '"weights/*.pt"' in text and '"weights/index.yaml"' in text
