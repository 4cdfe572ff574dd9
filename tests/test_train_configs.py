"""Every shipped config resolves, names a registered model, and the paper settings are the paper's."""

from pathlib import Path

import pytest

from eventdc.config import load_config
from eventdc.models import list_models

CONFIGS = sorted(p for p in (Path(__file__).resolve().parents[1] / "configs").glob("*/*.yaml")
                 if not p.parent.name.startswith("_") and p.parent.name not in ("cpu-bench", "pilot", "design"))
PILOT = sorted((Path(__file__).resolve().parents[1] / "configs" / "pilot").glob("[!_]*.yaml"))
BENCH = sorted((Path(__file__).resolve().parents[1] / "configs" / "cpu-bench").glob("[!_]*.yaml"))
PRESETS = ("eventdc", "eventdc-half", "eventdc-quarter", "eventdc-effb0", "eventdc-tiny")


def test_a_config_for_every_preset_and_dataset():
    names = {(p.parent.name, p.stem) for p in CONFIGS}
    for preset in PRESETS:
        for stem in ("real-gpu", "real-cpu", "semisyn-gpu", "semisyn-cpu", "fullsyn-gpu", "fullsyn-cpu"):
            assert (preset, stem) in names


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_config_resolves(path):
    cfg = load_config(path)
    assert cfg["model"]["name"] == path.parent.name
    assert cfg["model"]["name"] in list_models()
    assert cfg["optim"]["lr"] == 1e-3 and cfg["schedule"] == {"warmup_fraction": 0.1, "initial_lr": 2e-5,
                                                              "final_lr": 2e-4}
    if path.stem.endswith("-gpu"):
        assert cfg["train"]["batch_size"] == 4 and cfg["device"] == "auto"  # 2 GPUs x 2
    else:
        assert cfg["device"] == "cpu" and cfg["train"]["batch_size"] == 2
    assert cfg["out_dir"] == f"runs/{path.parent.name}/{path.stem}"



def test_cpu_bench_methods_share_one_budget():
    import importlib.util

    spec = importlib.util.spec_from_file_location("cpu_bench", Path(__file__).resolve().parents[1] / "benchmarks" / "cpu_bench.py")
    cpu_bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cpu_bench)
    assert {p.stem for p in BENCH} == set(cpu_bench.TRAINED)
    budgets = set()
    for path in BENCH:
        cfg = load_config(path)
        assert cfg["model"]["name"] in list_models()
        assert cfg["out_dir"] == f"runs/cpu-bench/{path.stem}"
        budgets.add((cfg["train"]["steps"], cfg["train"]["batch_size"], tuple(cfg["data"]["crop"]), cfg["optim"]["lr"],
                     cfg["data"]["root"], cfg["seed"], cfg["loss"]["w_mot"]))
    assert len(budgets) == 1


@pytest.mark.parametrize("path", PILOT, ids=lambda p: p.name)
def test_pilot_configs_build_their_model_on_the_bench_protocol(path):
    from eventdc.models import build_model

    cfg = load_config(path)
    bench = load_config(BENCH[0])
    assert cfg["out_dir"] == f"runs/pilot/{path.stem}" and cfg["data"]["root"] == "data/pilot"
    for key in ("steps", "batch_size"):
        assert cfg["train"][key] == bench["train"][key]
    assert cfg["loss"] == bench["loss"] and cfg["data"]["crop"] == bench["data"]["crop"]
    build_model(cfg["model"]["name"], **cfg["model"]["overrides"])
