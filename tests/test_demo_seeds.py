"""benchmarks/demo_seeds.py: which cpu-bench runs it scores on the demo's scenes."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _module():
    spec = importlib.util.spec_from_file_location("demo_seeds", ROOT / "benchmarks" / "demo_seeds.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_tiny_pairs_are_the_finished_pairs_of_long_budgets_by_budget_then_seed(tmp_path):
    demo_seeds = _module()

    def run(name, finished=True):
        (tmp_path / name / "checkpoints").mkdir(parents=True)
        if finished:
            (tmp_path / name / "checkpoints" / "last.pt").write_bytes(b"")

    for name in ("eventdc-tiny.steps8000", "eventdc-tiny-no-events.steps8000",
                 "eventdc-tiny.steps8000.seed2", "eventdc-tiny-no-events.steps8000.seed2",
                 "eventdc-tiny.steps12000.seed1", "eventdc-tiny-no-events.steps12000.seed1",
                 "eventdc-tiny.steps4000", "eventdc-tiny-no-events.steps4000",  # under 8000 steps
                 "eventdc-tiny", "eventdc-tiny-no-events",  # the common budget
                 "eventdc-tiny.steps8000.seed1"):  # its twin missing
        run(name)
    run("eventdc-tiny.steps8000.seed3")
    run("eventdc-tiny-no-events.steps8000.seed3", finished=False)  # still training
    assert demo_seeds.tiny_pairs(tmp_path) == [
        ("eventdc-tiny.steps8000", "eventdc-tiny-no-events.steps8000"),
        ("eventdc-tiny.steps8000.seed2", "eventdc-tiny-no-events.steps8000.seed2"),
        ("eventdc-tiny.steps12000.seed1", "eventdc-tiny-no-events.steps12000.seed1")]
    assert demo_seeds.tiny_pairs(tmp_path / "absent") == []
