"""eventdc eval: numbers equal `eventdc metrics` on the saved predictions; methods by name; errors."""

import json
import shutil

import numpy as np
import pytest
import torch

import trainkit
from trainkit import one_thread  # noqa: F401  (autouse)
from eventdc.cli import main
from eventdc.datasets import EventDCDataset
from eventdc.metrics import MetricAccumulator
from eventdc.models.baselines.classical import nearest_fill


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    return tmp_path_factory.getbasetemp()


def test_eval_equals_metrics_on_saved_predictions(base, tmp_path, capsys):
    ckpt = trainkit.tiny_checkpoint(base, trainkit.TINY)
    data = base / "trainkit_toy"
    out = tmp_path / "pred"
    assert main(["eval", "--data", str(data), "--split", "test", "--checkpoint", str(ckpt),
                 "--json", str(tmp_path / "eval.json"), "--save-pred", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "| all |" in printed and "| dynamic |" in printed and "| static |" in printed
    assert main(["metrics", "--pred", str(out / "pred"), "--gt", str(out / "gt"), "--motion", str(out / "motion"),
                 "--sparse", str(out / "sparse"), "--json", str(tmp_path / "metrics.json")]) == 0
    evaluated = json.loads((tmp_path / "eval.json").read_text())
    rescored = json.loads((tmp_path / "metrics.json").read_text())
    assert evaluated == rescored
    assert {"lidar_fov", "lidar_fov_dynamic"} <= set(evaluated)
    assert evaluated["lidar_fov"]["num_images"] == evaluated["all"]["num_images"]
    assert evaluated["all"]["num_images"] == len(EventDCDataset(data, "test"))
    assert sorted(p.name for p in (out / "pred" / "toy_000").iterdir()) == sorted(
        p.name for p in (data / "toy_000" / "gt").iterdir())


def test_non_learned_method_by_name_matches_a_direct_computation(base, tmp_path):
    data = trainkit.toy_dataset(base / "trainkit_toy")
    assert main(["eval", "--data", str(data), "--split", "val", "--model", "nearest",
                 "--json", str(tmp_path / "nearest.json")]) == 0
    acc = MetricAccumulator()
    for sample in EventDCDataset(data, "val"):
        pred = np.round(nearest_fill(sample["sparse"][0].numpy()) * 256) / 256  # the PNG grid
        acc.add(pred, sample["gt"][0].numpy(), sample["motion"][0].numpy(), sample["sparse"][0].numpy())
    got = json.loads((tmp_path / "nearest.json").read_text())
    assert list(got) == list(acc.result()) and "lidar_fov" in got
    for region, values in acc.result().items():
        for k, v in values.items():
            assert got[region][k] == pytest.approx(v, rel=1e-9), (region, k)


def test_eval_errors(base, tmp_path, capsys):
    data = trainkit.toy_dataset(base / "trainkit_toy")
    ckpt = trainkit.tiny_checkpoint(base)
    cases = [
        (["--model", trainkit.TEST_MODEL], "is learned: give its --checkpoint"),
        (["--checkpoint", str(ckpt), "--model", "nearest"], f"checkpoint is of model '{trainkit.TEST_MODEL}'"),
        ([], "give --checkpoint CKPT"),
        (["--model", "nope"], "unknown model 'nope'"),
    ]
    for extra, message in cases:
        assert main(["eval", "--data", str(data), *extra]) == 2
        assert message in capsys.readouterr().err
    assert main(["eval", "--data", str(tmp_path / "missing"), "--model", "nearest"]) == 2
    assert "dataset folder not found" in capsys.readouterr().err
    empty = tmp_path / "empty"
    shutil.copytree(data, empty)
    (empty / "splits" / "test.txt").write_text("")
    assert main(["eval", "--data", str(empty), "--model", "nearest"]) == 2
    assert "split 'test' has no samples" in capsys.readouterr().err


def test_eval_refuses_empty_selections(base, tmp_path, capsys):
    data = trainkit.toy_dataset(base / "trainkit_toy")
    args = ["eval", "--data", str(data), "--model", "nearest", "--json", str(tmp_path / "m.json")]
    cases = [(["--min-depth", "100", "--max-depth", "1"], "above max depth"),
             (["--min-depth", "1e6"], "no valid GT pixel")]
    for extra, message in cases:
        assert main(args + extra) == 2
        lines = [ln for ln in capsys.readouterr().err.replace("\r", "\n").splitlines() if ln.strip()]
        errors = [ln for ln in lines if ln.startswith("error: ")]  # the rest: the erased progress bar
        assert errors == lines[-1:] and "empty selection" in errors[0] and message in errors[0], lines
    for extra in (["--min-depth", "nan"], ["--max-samples", "-1"]):  # refused as they are parsed
        assert main(args + extra) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and err.startswith(f"error: argument {extra[0]}: ") and extra[1] in err
    assert not (tmp_path / "m.json").exists()
