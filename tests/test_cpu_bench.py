"""benchmarks/cpu_bench.py: the shared-cache evaluation gives exactly ``eventdc eval``'s numbers."""

import importlib.util
import json
from pathlib import Path

import pytest

from trainkit import tiny_checkpoint, toy_dataset

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "cpu_bench.py"


@pytest.fixture()
def cpu_bench(tmp_path, monkeypatch):
    spec = importlib.util.spec_from_file_location("cpu_bench", BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    data = toy_dataset(tmp_path / "toy")
    monkeypatch.setattr(module, "DATA", {"blur": data, "no-blur": data})
    monkeypatch.setattr(module, "RESULTS", tmp_path / "results")
    (tmp_path / "results").mkdir()
    return module


def test_eval_worker_equals_eventdc_eval(cpu_bench, tmp_path, monkeypatch):
    from eventdc.evaluate import evaluate_method, load_method

    ckpt = tiny_checkpoint(tmp_path, model="eventdc-tiny")
    monkeypatch.setattr(cpu_bench, "TRAINED", {"eventdc-tiny": 1.0})
    monkeypatch.setattr(cpu_bench, "checkpoint_of", lambda method: ckpt)
    cpu_bench.main(["eval-worker", "blur", "eventdc-tiny", "nearest"])
    for name, source in (("eventdc-tiny", {"checkpoint": str(ckpt)}), ("nearest", {"model": "nearest"})):
        got = json.loads((tmp_path / "results" / f"{name}.blur.json").read_text())
        want = evaluate_method(load_method(**source), cpu_bench.DATA["blur"], "test", progress=False)
        assert got.keys() == want.keys()
        for region in want:
            assert got[region] == pytest.approx(want[region], rel=1e-12), (name, region)


def test_groups_balance_the_cost(cpu_bench):
    groups = cpu_bench._groups(["nlspn-cpu", "lpnet-cpu", "eventdc-tiny", "s2d-cpu", "nearest"], 2)
    cost = lambda g: sum(cpu_bench.TRAINED.get(m, 0.3) for m in g)
    assert sorted(m for g in groups for m in g) == sorted(["nlspn-cpu", "lpnet-cpu", "eventdc-tiny", "s2d-cpu", "nearest"])
    assert abs(cost(groups[0]) - cost(groups[1])) <= max(cpu_bench.TRAINED.values())
