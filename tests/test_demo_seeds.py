"""benchmarks/demo_seeds.py: which cpu-bench runs it scores on the demo's scenes."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _module(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))  # it imports cpu_bench from beside it
    spec = importlib.util.spec_from_file_location("demo_seeds", ROOT / "benchmarks" / "demo_seeds.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_tiny_pairs_are_the_finished_pairs_of_long_budgets_by_budget_then_seed(tmp_path, monkeypatch):
    from eventdc.checkpoint import save_checkpoint

    demo_seeds = _module(monkeypatch)
    monkeypatch.setattr(demo_seeds.cpu_bench, "RUNS", tmp_path)

    def run(name, step=None):  # a last.pt at ``step`` (default: the run's budget, i.e. finished)
        steps = int(name.split(".steps")[1].split(".")[0]) if ".steps" in name else 2000
        save_checkpoint(tmp_path / name / "checkpoints" / "last.pt",
                        {"step": steps if step is None else step, "model_spec": {}, "model": {}, "config": {}})

    for name in ("eventdc-tiny.steps8000", "eventdc-tiny-no-events.steps8000",
                 "eventdc-tiny.steps8000.seed2", "eventdc-tiny-no-events.steps8000.seed2",
                 "eventdc-tiny.steps12000.seed1", "eventdc-tiny-no-events.steps12000.seed1",
                 "eventdc-tiny.steps4000", "eventdc-tiny-no-events.steps4000",  # under 8000 steps
                 "eventdc-tiny", "eventdc-tiny-no-events",  # the common budget
                 "eventdc-tiny.steps8000.seed1"):  # its twin missing
        run(name)
    run("eventdc-tiny.steps8000.seed3")
    run("eventdc-tiny-no-events.steps8000.seed3", step=7750)  # still training: an intermediate last.pt
    assert demo_seeds.tiny_pairs() == [
        ("eventdc-tiny.steps8000", "eventdc-tiny-no-events.steps8000"),
        ("eventdc-tiny.steps8000.seed2", "eventdc-tiny-no-events.steps8000.seed2"),
        ("eventdc-tiny.steps12000.seed1", "eventdc-tiny-no-events.steps12000.seed1")]
    monkeypatch.setattr(demo_seeds.cpu_bench, "RUNS", tmp_path / "absent")
    assert demo_seeds.tiny_pairs() == []
