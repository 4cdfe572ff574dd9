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
    monkeypatch.setattr(module, "DATA", {name: data for name in module.DATA})
    monkeypatch.setattr(module, "RESULTS", tmp_path / "results")
    monkeypatch.setattr(module, "RUNS", tmp_path / "runs")  # nothing a test runs writes beside the real runs
    (tmp_path / "results").mkdir()
    return module


def test_eval_worker_equals_eventdc_eval(cpu_bench, tmp_path, monkeypatch):
    from eventdc.runtime.scoring import evaluate_method, load_method

    ckpt = tiny_checkpoint(tmp_path, model="eventdc-tiny")
    monkeypatch.setattr(cpu_bench, "TRAINED", {"eventdc-tiny": 1.0})
    monkeypatch.setattr(cpu_bench, "checkpoint_of", lambda run: ckpt)
    cpu_bench.main(["eval-worker", "blur", "eventdc-tiny", "nearest"])
    for name, source in (("eventdc-tiny", {"checkpoint": str(ckpt)}), ("nearest", {"model": "nearest"})):
        for cap, max_depth in (("80m", 80.0), ("full", None)):
            got = json.loads(cpu_bench.result_path(name, "blur", cap).read_text())
            want = evaluate_method(load_method(**source), cpu_bench.DATA["blur"], "test", progress=False,
                                   max_depth=max_depth)
            assert got.keys() == want.keys() and "lidar_fov" in got
            for region in want:
                assert got[region] == pytest.approx(want[region], rel=1e-12), (name, cap, region)


def test_run_names_and_convergence(cpu_bench, tmp_path, monkeypatch):
    steps = cpu_bench.protocol_steps("eventdc-tiny")
    assert cpu_bench.run_name("eventdc-tiny") == "eventdc-tiny" == cpu_bench.run_name("eventdc-tiny", steps)
    assert cpu_bench.run_name("eventdc-tiny", steps * 4, 1) == f"eventdc-tiny.steps{steps * 4}.seed1"
    assert cpu_bench.method_of(f"cspn-cpu.steps{steps * 4}.seed1") == "cspn-cpu"
    monkeypatch.setattr(cpu_bench, "RUNS", tmp_path / "runs")
    history = [{"step": s, "lidar_fov/rmse_mm": v} for s, v in ((500, 3000.0), (1000, 2000.0), (1500, 1900.0),
                                                              (2000, 1881.0))]
    (tmp_path / "runs" / "r").mkdir(parents=True)
    (tmp_path / "runs" / "r" / "val_history.json").write_text(json.dumps(history))
    last_step, change = cpu_bench.convergence("r")
    assert last_step == 2000 and change == pytest.approx((1881 - 1900) / 1900)  # from step 1500 (3/4) on
    assert cpu_bench.convergence("missing") == (0, None)


def test_val_margins_are_the_twins_margin_at_the_shared_validations_of_the_last_quarter(cpu_bench, tmp_path):
    def history(values):  # step -> (lidar_fov_dynamic, dynamic) RMSE
        return json.dumps([{"step": s, "lidar_fov_dynamic/rmse_mm": a, "dynamic/rmse_mm": b}
                           for s, (a, b) in values.items()])

    (tmp_path / "results").mkdir(exist_ok=True)
    tiny = {500: (1.0, 1.0), 1000: (900.0, 1900.0), 1500: (950.0, 2000.0), 1750: (1.0, 1.0), 2000: (800.0, 2100.0)}
    twin = {500: (2.0, 2.0), 1000: (1000.0, 2000.0), 1500: (1000.0, 2000.0), 2000: (1000.0, 2000.0)}
    (tmp_path / "results" / "eventdc-tiny.steps2000.seed3.val_history.json").write_text(history(tiny))
    (tmp_path / "results" / "eventdc-tiny-no-events.steps2000.seed3.val_history.json").write_text(history(twin))
    margins = cpu_bench.val_margins(".steps2000.seed3")
    # 1000 is before the last quarter, 1750 only in one history; positive = eventdc-tiny below its twin
    assert [step for step, _ in margins] == [1500, 2000]
    assert margins[0][1] == pytest.approx([5.0, 0.0]) and margins[1][1] == pytest.approx([20.0, -5.0])
    assert cpu_bench.val_margins(".steps4000") == []  # no histories


def test_steps_and_seed_must_be_valid(cpu_bench):
    for bad in (["train", "--steps", "0"], ["train", "--seed", "-1"], ["eval", "--steps", "x"]):
        with pytest.raises(SystemExit):
            cpu_bench.main(bad)


def test_groups_balance_the_cost(cpu_bench):
    groups = cpu_bench._groups(["nlspn-cpu", "lpnet-cpu", "eventdc-tiny", "s2d-cpu", "nearest"], 2)
    cost = lambda g: sum(cpu_bench.TRAINED.get(m, 0.3) for m in g)
    assert sorted(m for g in groups for m in g) == sorted(["nlspn-cpu", "lpnet-cpu", "eventdc-tiny", "s2d-cpu", "nearest"])
    assert abs(cost(groups[0]) - cost(groups[1])) <= max(cpu_bench.TRAINED.values())


def test_results_older_than_the_weights_are_scored_again(cpu_bench, tmp_path, monkeypatch):
    import os

    monkeypatch.setattr(cpu_bench, "RUNS", tmp_path / "runs")
    for cap in cpu_bench.CAPS:
        cpu_bench.result_path("eventdc-tiny", "blur", cap).write_text("{}")
    assert cpu_bench.scored("eventdc-tiny", "blur")  # no weights here (a clone): the committed results stand
    weights = cpu_bench.checkpoint_of("eventdc-tiny")
    weights.parent.mkdir(parents=True)
    weights.write_bytes(b"weights")
    results = [cpu_bench.result_path("eventdc-tiny", "blur", cap) for cap in cpu_bench.CAPS]
    for path in results:
        os.utime(path, (1000.0, 1000.0))
    os.utime(weights, (2000.0, 2000.0))  # retrained, or another run copied in, after the scoring
    assert not cpu_bench.scored("eventdc-tiny", "blur")
    os.utime(results[0], (3000.0, 3000.0))
    assert not cpu_bench.scored("eventdc-tiny", "blur")  # every cap must be newer
    for path in results:
        os.utime(path, (3000.0, 3000.0))
    assert cpu_bench.scored("eventdc-tiny", "blur")
    results[1].unlink()
    assert not cpu_bench.scored("eventdc-tiny", "blur")


def test_a_baseline_is_compared_in_its_own_seed_where_it_has_one(cpu_bench):
    def score(run, test_set="blur"):
        cpu_bench.result_path(run, test_set).write_text(json.dumps({"lidar_fov": {"rmse_mm": 1.0}}))

    for run in ("ognidc-cpu", "ognidc-cpu.seed1", "ognidc-cpu.steps4000", "cspn-cpu"):
        score(run)
    score("cspn-cpu.seed1", "fresh")  # scored on another set only
    assert cpu_bench.baseline_run("ognidc-cpu", "", "blur") == "ognidc-cpu"
    assert cpu_bench.baseline_run("ognidc-cpu", ".seed1", "blur") == "ognidc-cpu.seed1"
    assert cpu_bench.baseline_run("ognidc-cpu", ".steps4000.seed1", "blur") == "ognidc-cpu.steps4000"
    assert cpu_bench.baseline_run("cspn-cpu", ".seed1", "blur") == "cspn-cpu"
    assert cpu_bench.baseline_run("cspn-cpu", ".seed1", "fresh") == "cspn-cpu.seed1"


def test_eval_skips_runs_still_training(cpu_bench, monkeypatch):
    steps = cpu_bench.protocol_steps("eventdc-tiny")
    assert cpu_bench.run_steps("eventdc-tiny") == steps and cpu_bench.run_steps("cspn-cpu.steps8000.seed1") == 8000
    monkeypatch.setattr(cpu_bench, "_finished_step", lambda run: steps - 250)  # an intermediate last.pt
    scored = []
    monkeypatch.setattr(cpu_bench, "_eval_group", lambda item: scored.append(item) or "")
    cpu_bench.main(["eval", "--jobs", "1", "--only", "eventdc-tiny", "nearest", "--sets", "blur"])
    assert scored == [(("nearest",), "blur")]


@pytest.mark.parametrize("design, method", [("eventdc-tiny-deskew-rays-event-time-w03-8k", "eventdc-tiny"),
                                            ("eventdc-tiny-deskew-rays-no-events-w03-8k", "eventdc-tiny-no-events"),
                                            ("eventdc-small-deskew-rays", "eventdc-small")])
def test_the_frozen_design_runs_are_the_cpu_bench_runs(design, method):
    """eventdc-tiny's 8000-step cpu-bench rows are design round 27's runs and its twin's that round's twin;
    eventdc-small's the run that gave it tiny's additions after round 6; all copied (docs/benchmark.md):
    their configs resolve to the same training (at the design run's steps) and the same model once the
    presets took the deskew, the rays and the event time."""
    from eventdc.config import load_config
    from eventdc.models import build_model

    root = BENCH.parents[1] / "configs"
    a, b = load_config(root / "design" / f"{design}.yaml"), load_config(root / "cpu-bench" / f"{method}.yaml")
    b["train"]["steps"] = a["train"]["steps"]  # cpu_bench.py train --steps N
    assert {k: v for k, v in a.items() if k not in ("name", "out_dir", "model")} == \
           {k: v for k, v in b.items() if k not in ("name", "out_dir", "model")}
    built = [build_model(c["model"]["name"], **c["model"]["overrides"]) for c in (a, b)]
    assert built[0].config == built[1].config


def test_every_test_set_has_a_command_a_title_and_the_fresh_ones_unused_seeds(cpu_bench, monkeypatch):
    """Each test set is generated by `cpu_bench.py data` and titled in the report; a fresh set draws a seed
    that neither the training data nor the design splits use, and no two fresh sets share one."""
    monkeypatch.syspath_prepend(str(BENCH.parent))
    import design

    assert set(cpu_bench.SYNTH) == set(cpu_bench.TITLES) == set(cpu_bench.DATA) == set(cpu_bench.TEST_SETS)
    seed = lambda args: args[args.index("--seed") + 1]
    fresh = [seed(args) for name, args in cpu_bench.SYNTH.items() if name.startswith("fresh")]
    used = {seed(cpu_bench.SYNTH["blur"]), seed(design.VAL3_SYNTH)}
    assert fresh and len(fresh) == len(set(fresh)) and not used & set(fresh)
    assert all(cpu_bench.SYNTH[name][cpu_bench.SYNTH[name].index("--val-sequences") + 1] == "0"
               for name in cpu_bench.SYNTH if name.startswith("fresh"))  # test sequences only


def test_paired_bootstrap_closed_forms(cpu_bench):
    a = {"s0": [1.0, 2.0], "s1": [3.0, float("nan")], "s2": [4.0, 6.0]}
    assert cpu_bench.paired_bootstrap(a, a, draws=200) == (0.0, 0.0, 0.0)
    # b twice a on every image: a change of exactly -50 % whatever sequences a draw picks
    doubled = {s: [2 * v for v in values] for s, values in a.items()}
    change, low, high = cpu_bench.paired_bootstrap(a, doubled, draws=200)
    assert change == pytest.approx(-0.5) and low == pytest.approx(-0.5) and high == pytest.approx(-0.5)
    # the point estimate is the ratio of the means over images (NaN skipped): 16 / 5 against 3 on every image
    flat = {s: [3.0] * len(values) for s, values in a.items()}
    change, low, high = cpu_bench.paired_bootstrap(a, flat, draws=500)
    assert change == pytest.approx(16 / 5 / 3 - 1)
    assert low < change < high  # the sequences differ, so the draws do
    with pytest.raises(ValueError, match="same images"):
        cpu_bench.paired_bootstrap(a, {"s0": [1.0, 2.0]})


def test_paired_per_image_values_average_to_eventdc_eval(cpu_bench, tmp_path, monkeypatch):
    from eventdc.runtime.scoring import evaluate_method, load_method

    ckpt = tiny_checkpoint(tmp_path, model="eventdc-tiny")
    monkeypatch.setattr(cpu_bench, "RUNS", tmp_path / "runs")
    (tmp_path / "runs" / "eventdc-tiny.steps8000").mkdir(parents=True)
    monkeypatch.setattr(cpu_bench, "checkpoint_of", lambda run: ckpt)
    for name, source in (("eventdc-tiny.steps8000", {"checkpoint": str(ckpt)}), ("nearest", {"model": "nearest"})):
        per_image = cpu_bench._per_image_rmse(name, "blur", ("lidar_fov", "all"))
        want = evaluate_method(load_method(**source), cpu_bench.DATA["blur"], "test", progress=False, max_depth=80.0)
        for region in ("lidar_fov", "all"):
            values = [v for values in per_image[region].values() for v in values if v == v]
            assert sum(values) / len(values) == pytest.approx(want[region]["rmse_mm"], rel=1e-9), (name, region)
            assert len(values) == want[region]["num_images"]


def test_eval_keeps_the_per_image_values_paired_reuses_while_the_weights_are_the_same(cpu_bench, tmp_path,
                                                                                      monkeypatch):
    import torch

    from eventdc.runtime import scoring

    def no_inference(*args, **kwargs):
        raise AssertionError("inference ran")

    ckpt = tiny_checkpoint(tmp_path, model="eventdc-tiny")
    monkeypatch.setattr(cpu_bench, "checkpoint_of", lambda run: ckpt)
    cpu_bench.main(["eval-worker", "blur", "eventdc-tiny"])
    kept = cpu_bench.per_image_path("eventdc-tiny", "blur")
    with monkeypatch.context() as m:
        m.setattr(scoring, "scored_images", no_inference)
        reused = cpu_bench._per_image_rmse("eventdc-tiny", "blur", cpu_bench.PAIRED_REGIONS)
    kept.unlink()
    recomputed = cpu_bench._per_image_rmse("eventdc-tiny", "blur", cpu_bench.PAIRED_REGIONS)
    assert json.dumps(reused) == json.dumps(recomputed)  # eval's pass keeps what paired's own pass computes
    assert kept.is_file()  # and paired kept it in turn
    cpu_bench._per_image_rmse("nearest", "blur", cpu_bench.PAIRED_REGIONS)
    assert not cpu_bench.per_image_path("nearest", "blur").exists()  # no weights to key a non-learned method on
    # other weights under the same run name: the kept values are stale and computed again
    state = torch.load(ckpt, weights_only=False)
    next(iter(state["model"].values())).add_(1.0)
    torch.save(state, ckpt)
    with monkeypatch.context() as m, pytest.raises(AssertionError, match="inference ran"):
        m.setattr(scoring, "scored_images", no_inference)
        cpu_bench._per_image_rmse("eventdc-tiny", "blur", cpu_bench.PAIRED_REGIONS)


def test_a_run_not_on_the_machine_loads_the_shipped_weights_only_where_they_are_its_own(cpu_bench, monkeypatch):
    shipped = cpu_bench.shipped_run("eventdc-tiny")  # the index names the run the shipped weights came from
    assert cpu_bench.method_of(shipped) == "eventdc-tiny" and cpu_bench.shipped_run("nearest") is None
    assert cpu_bench.method_source("nearest") == {"model": "nearest"}
    assert cpu_bench.method_source(shipped) == {"checkpoint": "eventdc-tiny"}
    other = "eventdc-tiny.steps3" if shipped != "eventdc-tiny.steps3" else "eventdc-tiny.steps5"
    with pytest.raises(SystemExit, match=f"{other}: no final weights .* is another run's; train it first"):
        cpu_bench.method_source(other)
    with pytest.raises(SystemExit, match="neither a trained method's run nor one of"):
        cpu_bench.method_source("nearest-fill")


def test_paired_command_prints_a_row_per_set_and_region(cpu_bench, capsys):
    cpu_bench.main(["paired", "--a", "nearest", "--b", "nearest", "--sets", "blur", "--draws", "20", "--threads", "1"])
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| blur |")]
    assert [row.split(" | ")[1] for row in rows] == list(cpu_bench.PAIRED_REGIONS)
    assert all(row.endswith("| +0.0 % | +0.0 to +0.0 % |") for row in rows)  # a method against itself


def test_paired_pools_every_fresh_sets_sequences_under_their_sets_names(cpu_bench, capsys):
    one = cpu_bench._per_image_rmse("nearest", "fresh", cpu_bench.PAIRED_REGIONS)
    pooled = cpu_bench._per_image_rmse("nearest", "fresh-pooled", cpu_bench.PAIRED_REGIONS)
    for region in cpu_bench.PAIRED_REGIONS:  # the fixture's test sets are one toy set, so five copies of it
        assert json.dumps(pooled[region]) == json.dumps({f"{t}/{seq}": v for t in cpu_bench.POOLED["fresh-pooled"]
                                                         for seq, v in one[region].items()})  # NaN too
    cpu_bench.main(["paired", "--a", "nearest", "--b", "nearest", "--sets", "fresh-pooled", "--draws", "20",
                    "--threads", "1"])
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| fresh-pooled |")]
    assert [row.split(" | ")[1] for row in rows] == list(cpu_bench.PAIRED_REGIONS)


def test_report_shows_only_the_chosen_test_sets(cpu_bench, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cpu_bench, "RUNS", tmp_path / "runs")
    (tmp_path / "runs").mkdir()
    for test_set in ("blur", "fresh-13"):
        cpu_bench.main(["eval-worker", test_set, "nearest"])
    nearest = json.loads(cpu_bench.result_path("nearest", "fresh-13").read_text())["lidar_fov"]["rmse_mm"]
    capsys.readouterr()
    cpu_bench.main(["report", "--sets", "fresh-13", "blur"])
    out = capsys.readouterr().out
    assert "`python benchmarks/cpu_bench.py report --sets blur fresh-13`" in out  # the tables' order
    titles = [line for line in out.splitlines() if line.startswith("### Common budget")]
    assert titles == [f"### Common budget, test set with {cpu_bench.TITLES[t]}" for t in ("blur", "fresh-13")]
    assert f"| nearest | {nearest:.0f} |" in out
    assert "| linear |" not in out  # a method without a score on the shown sets has no row
    cpu_bench.main(["report"])
    assert len([line for line in capsys.readouterr().out.splitlines()
                if line.startswith("### Common budget")]) == len(cpu_bench.TEST_SETS)


def test_a_history_is_archived_with_the_headline_scores_only(cpu_bench, tmp_path, monkeypatch):
    """Scoring a retrained run on one other set keeps the committed history (that of the weights whose
    headline scores are committed); scoring it on the headline set, or a run without one, archives its own."""
    ckpt = tiny_checkpoint(tmp_path, model="eventdc-tiny")
    monkeypatch.setattr(cpu_bench, "TRAINED", {"eventdc-tiny": 1.0})
    monkeypatch.setattr(cpu_bench, "RUNS", tmp_path / "runs")
    monkeypatch.setattr(cpu_bench, "checkpoint_of", lambda run: ckpt)
    (tmp_path / "runs" / "eventdc-tiny").mkdir(parents=True)
    (tmp_path / "runs" / "eventdc-tiny" / "val_history.json").write_text('[{"step": 2}]')
    archived = cpu_bench.RESULTS / "eventdc-tiny.val_history.json"
    cpu_bench.main(["eval-worker", "fresh-13", "eventdc-tiny"])
    assert archived.read_text() == '[{"step": 2}]'  # none archived yet: this one
    archived.write_text('[{"step": 1}]')  # the original run's
    cpu_bench.main(["eval-worker", "fresh-13", "eventdc-tiny"])
    assert archived.read_text() == '[{"step": 1}]'
    cpu_bench.main(["eval-worker", cpu_bench.HEADLINE[1], "eventdc-tiny"])
    assert archived.read_text() == '[{"step": 2}]'


def test_report_compares_with_the_baselines_only_where_eventdc_tiny_is_scored(cpu_bench, tmp_path, monkeypatch, capsys):
    """The best-baseline table has a row per budget and test set on which eventdc-tiny has a score, as the other
    tables leave out rows without a number."""
    import shutil

    ckpt = tiny_checkpoint(tmp_path, model="eventdc-tiny")
    monkeypatch.setattr(cpu_bench, "TRAINED", {"eventdc-tiny": 1.0})
    monkeypatch.setattr(cpu_bench, "checkpoint_of", lambda run: ckpt)
    cpu_bench.main(["eval-worker", "blur", "eventdc-tiny"])
    for test_set in ("blur", "fresh-13"):  # a baseline scored on both sets (eventdc-tiny's numbers, copied)
        for cap in cpu_bench.CAPS:
            shutil.copy(cpu_bench.result_path("eventdc-tiny", "blur", cap), cpu_bench.result_path("ognidc-cpu", test_set, cap))
    capsys.readouterr()
    cpu_bench.main(["report", "--sets", "blur", "fresh-13"])
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| common | ")]
    assert [row.split(" | ")[1] for row in rows if "ognidc-cpu:" in row] == ["blur"]
    assert "| common | blur | ognidc-cpu: +0 (+0.0 %) |" in "\n".join(rows)


def test_report_tells_each_target_met_or_missed_to_two_decimals(cpu_bench, tmp_path, capsys):
    """The targets table: eventdc-tiny against the best baseline of each region (a different one per region
    where that is the best) and against its twin of the same budget and seed, as % of the comparison's RMSE."""
    def score(run, **rmse):
        cpu_bench.result_path(run, "blur").write_text(
            json.dumps({region: {"rmse_mm": v, "mae_mm": v} for region, v in rmse.items()}))

    score("eventdc-tiny.steps8000", lidar_fov=100.0, lidar_fov_dynamic=90.0, dynamic=95.0)
    score("eventdc-tiny-no-events.steps8000", lidar_fov=100.0, lidar_fov_dynamic=95.0, dynamic=100.0)
    score("ognidc-cpu.steps8000", lidar_fov=100.0, lidar_fov_dynamic=100.0, dynamic=100.0)
    score("cspn-cpu.steps8000", lidar_fov=101.0, lidar_fov_dynamic=101.0, dynamic=96.0)  # the best on dynamic
    score("eventdc-tiny.steps8000.seed1", lidar_fov=99.0, lidar_fov_dynamic=80.0, dynamic=80.0)  # no twin, no baseline seed 1
    capsys.readouterr()
    cpu_bench.main(["report", "--sets", "blur"])
    out = capsys.readouterr().out
    table = out[out.index("### The model's targets"):]
    rows = {line.split(" | ")[0][2:]: line for line in table.splitlines() if line.startswith("| .steps")}
    assert rows[".steps8000"] == ("| .steps8000 | blur | +0.00 % met | +10.00 % met | +1.04 % missed | +5.26 % met | "
                                  "+5.00 % met |")
    # seed 1 has no baseline run of its own: seed 0's at the same budget; no twin: no number
    assert rows[".steps8000.seed1"] == "| .steps8000.seed1 | blur | +1.00 % met | +20.00 % met | +16.67 % met | - | - |"


def test_report_gives_each_targets_mean_lowest_and_count_over_the_seeds(cpu_bench, capsys):
    """The seeds table: per budget and test set, the mean of the seeds' margins (the targets table's), the lowest,
    and in how many seeds the target is met; a budget with a single scored pair has no row, and a seed whose
    baseline is seed 0's stand-in counts against its twin only."""
    def score(run, lfd, dyn):
        cpu_bench.result_path(run, "blur").write_text(json.dumps(
            {region: {"rmse_mm": v, "mae_mm": v} for region, v in
             {"lidar_fov": 100.0, "lidar_fov_dynamic": lfd, "dynamic": dyn}.items()}))

    score("eventdc-tiny.steps8000", 90.0, 96.0)
    score("eventdc-tiny-no-events.steps8000", 100.0, 100.0)  # 10 % and 4 %
    score("eventdc-tiny.steps8000.seed1", 97.0, 94.0)
    score("eventdc-tiny-no-events.steps8000.seed1", 100.0, 100.0)  # 3 % and 6 %
    score("eventdc-tiny.steps8000.seed2", 80.0, 80.0)  # no twin: left out of the pairs
    score("eventdc-tiny.steps4000", 90.0, 90.0)
    score("eventdc-tiny-no-events.steps4000", 100.0, 100.0)  # one seed only
    score("eventdc-tiny.steps8000.seed4", 80.0, 80.0)
    score("eventdc-tiny-no-events.steps8000.seed4", 100.0, 100.0)  # 20 % and 20 %, no baseline run of seed 4
    score("ognidc-cpu.steps8000", 100.0, 100.0)  # seeds 0 and 1 against their own: 10 / 3 % and 4 / 6 %
    score("ognidc-cpu.steps8000.seed1", 100.0, 100.0)
    capsys.readouterr()
    cpu_bench.main(["report", "--sets", "blur"])
    out = capsys.readouterr().out
    table = out[out.index("### The model's targets over the seeds"):]
    rows = [line for line in table.splitlines() if line.startswith("| .steps") or line.startswith("| common")]
    # against the baseline seeds 0 and 1; the sd (n - 1) of two is |a - b| / sqrt(2): 7 / 1.414 = 4.95, 2 / 1.414 = 1.41
    # against the twin seeds 0, 1 and 4: 10, 3, 20 (sd sqrt(73) = 8.54) and 4, 6, 20 (sd sqrt(76) = 8.72)
    assert rows == ["| .steps8000 | blur | 0, 1, 4 | +0.00 % met (sd 0.00; lowest +0.00 %; 2 of 2 seeds) | "
                    "+6.50 % missed (sd 4.95; lowest +3.00 %; 1 of 2 seeds) | "
                    "+5.00 % missed (sd 1.41; lowest +4.00 %; 0 of 2 seeds) | "
                    "+11.00 % met (sd 8.54; lowest +3.00 %; 2 of 3 seeds) | +10.00 % met (sd 8.72; lowest +4.00 %; 2 of 3 seeds) |"]


def test_fresh_pooled_is_the_mean_per_image_rmse_over_every_fresh_sets_images(cpu_bench, capsys):
    """fresh-pooled weighs each fresh set's RMSE by its images with the region; its rows appear only where every
    fresh set is chosen and scored."""
    fresh = cpu_bench.POOLED["fresh-pooled"]
    assert fresh == ("fresh", "fresh-11", "fresh-13", "fresh-17", "fresh-19")

    def score(run, test_set, rmse, images):
        cpu_bench.result_path(run, test_set).write_text(json.dumps(
            {region: {"rmse_mm": rmse, "mae_mm": rmse, "num_images": images}
             for region in ("lidar_fov", "lidar_fov_dynamic", "dynamic")}))

    for run in ("eventdc-tiny.steps8000", "eventdc-tiny-no-events.steps8000", "ognidc-cpu.steps8000"):
        score(run, "blur", 100.0, 400)  # the report's runs are those scored on the key set
    for i, test_set in enumerate(fresh):  # the twin at 100 mm everywhere; tiny at 90 mm on 400 images, else 96
        score("eventdc-tiny.steps8000", test_set, 90.0 if i == 0 else 96.0, 400 if i < 3 else 1200)
        score("eventdc-tiny-no-events.steps8000", test_set, 100.0, 400 if i < 3 else 1200)
        score("ognidc-cpu.steps8000", test_set, 100.0, 400 if i < 3 else 1200)
    pooled = (90.0 * 400 + 96.0 * (400 + 400 + 1200 + 1200)) / 3600
    assert cpu_bench._rmse("eventdc-tiny.steps8000", "dynamic", "fresh-pooled") == pytest.approx(pooled)
    assert cpu_bench.target_margin(".steps8000", "dynamic", "twin", "fresh-pooled") == pytest.approx(100 - pooled)
    capsys.readouterr()
    cpu_bench.main(["report", "--sets", *fresh])
    out = capsys.readouterr().out
    assert "| .steps8000 | fresh-pooled | ognidc-cpu: +5 (+4.7 %) |" in out  # the best-baseline table's row
    table = out[out.index("### The model's targets"):]
    row = next(line for line in table.splitlines() if line.startswith("| .steps8000 | fresh-pooled |"))
    assert row == "| .steps8000 | fresh-pooled | +4.67 % met | +4.67 % missed | +4.67 % missed | +4.67 % missed | +4.67 % missed |"
    cpu_bench.main(["report", "--sets", *fresh[:-1]])  # not every fresh set chosen: no pooled row
    assert "fresh-pooled |" not in capsys.readouterr().out
    cpu_bench.result_path("ognidc-cpu.steps8000", "fresh-19").unlink()  # one set unscored: no pooled number
    assert cpu_bench._rmse("ognidc-cpu.steps8000", "dynamic", "fresh-pooled") == float("inf")
