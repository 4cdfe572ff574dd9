"""benchmarks/design.py: the detector's ROC AUC against the pairwise definition, and the design configs."""

import importlib.util
import itertools
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def design():
    spec = importlib.util.spec_from_file_location("design", ROOT / "benchmarks" / "design.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _pairwise_auc(score, positive):
    """P(score of a positive > score of a negative) + half the ties, over every pair (the definition)."""
    pos, neg = score[positive], score[~positive]
    wins = sum((p > n) + 0.5 * (p == n) for p, n in itertools.product(pos, neg))
    return wins / (len(pos) * len(neg))


def test_roc_auc_equals_the_pairwise_definition_with_ties(design):
    rng = np.random.default_rng(0)
    for _ in range(20):
        score = rng.integers(0, 5, size=40).astype(float)  # many ties
        positive = rng.random(40) < 0.3
        assert design.roc_auc(score, positive) == pytest.approx(_pairwise_auc(score, positive))
    assert design.roc_auc(np.ones(6), np.array([1, 0, 1, 0, 0, 0], bool)) == 0.5  # a constant score: chance
    assert design.roc_auc(np.arange(4.0), np.array([0, 0, 1, 1], bool)) == 1.0
    assert np.isnan(design.roc_auc(np.arange(3.0), np.zeros(3, bool)))  # no positive: undefined


def test_design_configs_build_and_train_on_the_benchmark_data(design):
    from eventdc.config import load_config
    from eventdc.losses import build_loss
    from eventdc.models import build_model

    assert design.variants()
    for name in design.variants():
        cfg = load_config(design.CONFIGS / f"{name}.yaml")
        # cpu-bench's protocol; a convergence run says its longer budget in its name (NAME-4k: 4000 steps)
        steps = int(name.rsplit("-", 1)[1][:-1]) * 1000 if name.endswith("k") and name[-2].isdigit() else 2000
        assert cfg["train"]["steps"] == steps and cfg["val"]["region"] == "lidar_fov"
        assert cfg["out_dir"] == f"runs/design/{name}"
        build_model(cfg["model"]["name"], **cfg["model"].get("overrides", {}))
        build_loss(cfg["loss"])


def test_the_rounds_rule_on_its_edges(design):
    """Rounds 6 to 11's rule: (a) better on lidar_fov, moving regions at most 1 % worse; (b) both moving
    regions at least 3 % better, lidar_fov at most 1 % worse; anything else is not adopted."""
    def change(fov, lfd, dyn):
        return {"lidar_fov": fov, "lidar_fov_dynamic": lfd, "dynamic": dyn}

    assert design.verdict(change(-0.001, 0.01, 0.0)) == "adopt (a)"
    assert design.verdict(change(-0.001, 0.0101, 0.0)) == "no"
    assert design.verdict(change(0.0, 0.0, 0.0)) == "no"  # level on lidar_fov is not better
    assert design.verdict(change(0.01, -0.03, -0.05)) == "adopt (b)"
    assert design.verdict(change(0.0101, -0.05, -0.05)) == "no"
    assert design.verdict(change(0.013, -0.042, -0.027)) == "no"  # round 10: dynamic short of 3 %
    assert design.verdict(change(-0.006, 0.042, 0.055)) == "no"  # round 9: moving objects worse
    # A latency round's candidate: at most 1 % worse on each region, better or not.
    latency_round = design.LATENCY_ROUNDS[0]
    assert design.verdict(change(0.01, 0.01, 0.01), latency_round) == "accuracy holds"
    assert design.verdict(change(0.0, 0.0, 0.0), latency_round) == "accuracy holds"
    assert design.verdict(change(-0.05, 0.0101, -0.05), latency_round) == "no"
    preset = [{"lidar_fov": 2458, "lidar_fov_dynamic": 2977}, {"lidar_fov": 2436, "lidar_fov_dynamic": 3033}]
    assert design.early_stop({"lidar_fov": 2664, "lidar_fov_dynamic": 3072}, preset)  # round 7's seed 0
    assert not design.early_stop({"lidar_fov": 2664, "lidar_fov_dynamic": 3000}, preset)  # within the presets
    assert not design.early_stop({"lidar_fov": 2440, "lidar_fov_dynamic": 3100}, preset)
    assert all(round_ >= 6 for round_ in design.CANDIDATES.values())
    assert set(design.CANDIDATES) <= set(design.variants())  # every candidate has its config


def test_the_weight_average_rounds_rules_on_their_edges(design):
    """Round 23: the weight average is worth proposing iff eventdc-tiny gains at least 1 point more than OGNI-DC on
    lidar_fov and loses at most 1 % on each moving region."""
    def change(fov, lfd=0.0, dyn=0.0):
        return {"lidar_fov": fov, "lidar_fov_dynamic": lfd, "dynamic": dyn}

    propose = "propose the protocol change"
    assert design.weight_average_verdict(change(-0.03), change(-0.02)) == propose
    assert design.weight_average_verdict(change(-0.03), change(-0.0201)) == "no"  # 0.99 points more
    assert design.weight_average_verdict(change(0.0), change(0.01)) == propose  # OGNI-DC worse with it
    assert design.weight_average_verdict(change(-0.05, 0.01, 0.01), change(0.0)) == propose
    assert design.weight_average_verdict(change(-0.05, 0.0101, 0.0), change(0.0)) == "no"
    assert design.weight_average_verdict(change(-0.05, 0.0, 0.0101), change(0.0)) == "no"
    # Round 24's: eventdc-tiny alone at 8000 steps, at least 1 % better on lidar_fov, moving regions at most 1 % worse.
    closed = "no: the weight average is closed as a lever for lidar_fov"
    assert design.weight_average_8k_verdict(change(-0.01, 0.01, 0.01)) != closed
    assert design.weight_average_8k_verdict(change(-0.0099)) == closed
    assert design.weight_average_8k_verdict(change(-0.05, 0.0101, 0.0)) == closed
    assert design.weight_average_8k_verdict(change(-0.05, 0.0, 0.0101)) == closed
    for runs in design.WEIGHT_AVERAGE_RUNS.values():
        for name, _ in runs.values():
            assert name in design.variants()  # each candidate has its config


def test_round_27s_rule_on_its_edges(design):
    """Round 27 (L_deskew 0.3 at 8000 steps) is adopted iff lidar_fov is at least 1.7 % below the preset's and both
    moving regions at least 10 % below OGNI-DC's."""
    preset, ognidc = {"lidar_fov": 1000.0}, {"lidar_fov_dynamic": 1000.0, "dynamic": 2000.0}
    candidate = lambda fov, moving, dynamic: {"lidar_fov": fov, "lidar_fov_dynamic": moving, "dynamic": dynamic}
    assert design.deskew_weight_8k_verdict(candidate(983.0, 900.0, 1800.0), preset, ognidc).startswith("adopt")
    assert design.deskew_weight_8k_verdict(candidate(983.1, 800.0, 1600.0), preset, ognidc).endswith("under 1.7 %")
    assert design.deskew_weight_8k_verdict(candidate(900.0, 900.1, 1600.0), preset, ognidc).endswith("OGNI-DC")
    assert design.deskew_weight_8k_verdict(candidate(900.0, 800.0, 1800.1), preset, ognidc).endswith("OGNI-DC")
    assert design.ROUND27_RUNS[0] in design.variants()


def test_topmost_point_below_reaches_up_its_columns(design):
    """Round 28's premise: each pixel takes the first point below it in its column within the reach, then the
    closest of 5 columns; a point is its own; nothing below, or only beyond the reach, gives 0."""
    import torch

    sparse = torch.zeros(1, 1, 40, 12)
    sparse[0, 0, 20, 2] = 8.0   # a far return high in column 2
    sparse[0, 0, 30, 2] = 4.0   # a nearer one lower down: the scan stops at the first
    sparse[0, 0, 25, 9] = 2.0
    found = design.topmost_point_below(sparse, 15, columns=1)[0, 0]
    assert found[20, 2] == 8.0 and found[5, 2] == 8.0 and found[4, 2] == 0.0  # 15 rows up, not 16
    assert found[21, 2] == 4.0 and found[30, 2] == 4.0 and found[31, 2] == 0.0
    assert found[10, 9] == 2.0 and found[26, 9] == 0.0 and found[:, 5].eq(0).all()
    closest = design.topmost_point_below(sparse, 15)[0, 0]  # the closest of columns x-2..x+2
    assert closest[10, 4] == 8.0 and closest[10, 5] == 0.0 and closest[22, 0] == 4.0 and closest[12, 7] == 2.0
    with pytest.raises(ValueError, match="2\\^k - 1"):
        design.topmost_point_below(sparse, 20)


def test_round_28s_gate_on_its_edges(design):
    """Train a candidate iff the GT-mask bound is at least 3 % below on both moving regions and at most 1 % above
    on lidar_fov."""
    as_is = {"lidar_fov": 1000.0, "lidar_fov_dynamic": 2000.0, "dynamic": 4000.0}
    bound = lambda fov, moving, dynamic: {"lidar_fov": fov, "lidar_fov_dynamic": moving, "dynamic": dynamic}
    assert design.top_extension_verdict(as_is, bound(1010.0, 1940.0, 3880.0))
    assert not design.top_extension_verdict(as_is, bound(1010.1, 1900.0, 3800.0))
    assert not design.top_extension_verdict(as_is, bound(1000.0, 1940.1, 3000.0))
    assert not design.top_extension_verdict(as_is, bound(1000.0, 1900.0, 3880.1))
    assert all(run.split(".seed")[0] in design.variants() for run in design.TOP_EXTENSION_RUNS)


def test_the_larger_design_split_judges_each_candidate_by_the_same_rule(design, tmp_path, monkeypatch):
    """The val3 table's change is the two-seed mean against the preset's, and its verdict is the rule's."""
    import json

    monkeypatch.setattr(design, "RESULTS", tmp_path)
    monkeypatch.setattr(design, "VAL3_DATA", tmp_path / "absent")  # nothing to score: the cache only

    def write(run, fov, lfd, dyn, static=3000.0):
        scores = {"sha256": "ab" * 32, "samples": 800, "lidar_fov": fov, "lidar_fov_dynamic": lfd, "dynamic": dyn,
                  "static": static}
        (tmp_path / f"{run.replace(' ', '-')}.val3.json").write_text(json.dumps(scores))

    assert design._val3_rows(design._val3_presets()) == []  # no preset scores: no table
    write(design.RERUN_RUNS[0], 2400, 3000, 3100)
    write(design.RERUN_RUNS[1], 2500, 3100, 3300)
    body = "eventdc-tiny-deskew-rays-body"
    write(body, 2350, 3000, 3100)  # seed 0: better on lidar_fov, level on moving objects
    write(f"{body}.seed1", 2500, 3130, 3300)  # mean: lidar_fov -1.0 %, lfd +0.5 %, dynamic 0.0 %
    write("eventdc-tiny-deskew-rays-integrate", 2600, 2900, 3000)  # a seed 0 alone is not judged yet
    write("ognidc-cpu", 2425, 3500, 3600)
    rows = {row.split(" | ")[1]: row for row in design._val3_rows(design._val3_presets())}
    assert rows[body].endswith("| -1.0 % / +0.5 % / +0.0 % | adopt (a) |")
    assert "| 2350 / 2500 | 3000 / 3130 |" in rows[body]
    assert rows["eventdc-tiny-deskew-rays-integrate"].endswith("| seed 0 only | pending (no seed 1) |")
    assert rows["ognidc-cpu (abababab)"].endswith("| -1.0 % / +14.8 % / +12.5 % | - |")  # against the preset's mean
    assert "eventdc-tiny-deskew-rays-w03" not in rows  # never scored there
    # Round 17 became the preset: round 18 is judged against it, the rounds before against the rerun only.
    write(design.ROUND17_RUNS[0], 2300, 3000, 3100)
    write(design.ROUND17_RUNS[1], 2500, 3100, 3300)
    pool = "eventdc-tiny-deskew-rays-event-time-pool"
    write(pool, 2400, 3000, 3100)
    write(f"{pool}.seed1", 2500, 3100, 3300)  # against round 17: lidar_fov +2.1 %, level on moving objects
    rows = {row.split(" | ")[1]: row for row in design._val3_rows(design._val3_presets())}
    assert rows[design.ROUND17_RUNS[0]].endswith("| -2.0 % / +0.0 % / +0.0 % | adopt (a) | - | - |")
    assert rows[pool].endswith("| +2.1 % / +0.0 % / +0.0 % | no |")
    assert rows[body].endswith("| adopt (a) | - | - |")  # round 9 was never judged against round 17
    assert rows["ognidc-cpu (abababab)"].endswith("| - | - | - |")
    # Round 25 is judged against round 17 retrained on its machine only; that rerun is listed under round 25.
    write(design.ROUND17_RERUN_RUNS[0], 2400, 3000, 3100)
    write(design.ROUND17_RERUN_RUNS[1], 2400, 3000, 3100)
    integrate4 = "eventdc-tiny-deskew-rays-event-time-integrate4"
    write(integrate4, 2400, 2880, 2976)
    write(f"{integrate4}.seed1", 2424, 2880, 2976)  # lidar_fov +0.5 %, both moving regions -4.0 %
    rows = {row.split(" | ")[1]: row for row in design._val3_rows(design._val3_presets())}
    assert rows[design.ROUND17_RERUN_RUNS[0]].startswith("| 25 |")
    assert rows[design.ROUND17_RERUN_RUNS[0]].endswith("| - | - | - | - | - | - |")
    assert rows[integrate4].startswith("| 25 |")
    assert rows[integrate4].endswith("| - | - | - | - | +0.5 % / -4.0 % / -4.0 % | adopt (b) |")
    assert rows[pool].endswith("| +2.1 % / +0.0 % / +0.0 % | no | - | - |")  # round 18: not against the rerun


def test_the_rounds_only_report_writes_both_tables(design, tmp_path, monkeypatch, capsys):
    """``report --rounds-only`` writes the rounds' tables from the cached scores and nothing else."""
    import json
    import types

    results, runs = tmp_path / "results", tmp_path / "runs"
    results.mkdir()
    monkeypatch.setattr(design, "RESULTS", results)
    monkeypatch.setattr(design, "RUNS", runs)
    monkeypatch.setattr(design, "VAL3_DATA", tmp_path / "absent")
    regions = {"lidar_fov": 2400.0, "lidar_fov_dynamic": 3000.0, "dynamic": 3100.0, "static": 3500.0}
    for run in (*design.PRESET_RUNS, *design.RERUN_RUNS):
        history = [{"step": 2000, **{f"{r}/rmse_mm": v for r, v in regions.items()}}]
        (results / f"{run}.val_history.json").write_text(json.dumps(history))
        (results / f"{run}.val3.json").write_text(json.dumps({"sha256": "0" * 64, "samples": 800, **regions}))
    design.cmd_report(types.SimpleNamespace(rounds_only=True))
    text = (runs / "rounds.md").read_text()
    assert text.count("| round | run |") == 2 and "larger design split" in text
    assert "| 5 | eventdc-tiny-deskew-rays-rerun | 2400 / 2400 |" in text
    assert "Round 9." not in text  # no diagnosis tables


def test_the_deskew_probe_moves_the_points_by_zero_the_learned_or_the_engines_displacement(design):
    """Round 14's probe: 'learned' is the model itself, 'zero' the model whose points are all taken at the image
    instant, and the engine's displacement moves each point by exactly its lidar_motion."""
    import torch

    from eventdc.models import build_model

    torch.manual_seed(0)
    model = build_model("eventdc-tiny", deskew_max_px=8, propagation_steps=0, motion_fill=0, lidar_trust=False).eval()
    head = model.residual_head
    with torch.no_grad():  # a learned velocity of 1.5 px per 10 ms to the right
        head.out.bias[head._velocity_channel] = 1.5
    x = {"rgb": torch.rand(1, 3, 32, 32), "events": torch.randn(1, 5, 32, 32), "sparse": torch.zeros(1, 1, 32, 32),
         "sparse_time": torch.zeros(1, 1, 32, 32), "K": torch.tensor([[[32.0, 0, 15.5], [0, 32.0, 15.5], [0, 0, 1]]])}
    x["sparse"][0, 0, 10, 10], x["sparse_time"][0, 0, 10, 10] = 20.0, -0.02
    motion = torch.zeros(1, 2, 32, 32)
    motion[0, 1, 10, 10] = 5.0  # the engine's: 5 px down
    with torch.no_grad():
        learned = design._displaced(model, "learned")(dict(x, lidar_motion=motion))
        zero = design._displaced(model, "zero")(dict(x, lidar_motion=motion))
        engine = design._displaced(model, "engine's")(dict(x, lidar_motion=motion))
        torch.testing.assert_close(learned["pred"], model(x)["pred"])
        torch.testing.assert_close(zero["pred"], model(dict(x, sparse_time=torch.zeros_like(x["sparse_time"])))["pred"])
    at = lambda out, v, u: float(out["initial"][0, 0, v, u])
    assert at(learned, 10, 13) == pytest.approx(20.0, rel=1e-4)  # 8 tanh(3/8) px right, rounded: 3
    assert at(zero, 10, 10) == pytest.approx(20.0, rel=1e-4)
    assert at(engine, 15, 10) == pytest.approx(20.0, rel=1e-4)
    inside = torch.zeros(1, 1, 32, 32)
    inside[0, 0, 8:12, 8:12] = 1  # the point lies on a moving object at the image instant
    with torch.no_grad():
        on_moving, on_others = (design._displaced(model, mode)(dict(x, lidar_motion=motion, motion=inside))
                                for mode in design.SPLIT_DISPLACEMENTS)
    assert at(on_moving, 15, 10) == pytest.approx(20.0, rel=1e-4)  # the engine's, there
    assert at(on_others, 10, 13) == pytest.approx(20.0, rel=1e-4)  # the learned one, there
    with torch.no_grad():  # the engine's 5 px lie in the 4-8 px band only
        in_band, out_of_band = (design._displaced(model, mode)(dict(x, lidar_motion=motion))
                                for mode in ("engine's where it is 4-8 px", "engine's where it is 0-2 px"))
    assert at(in_band, 15, 10) == pytest.approx(20.0, rel=1e-4)
    assert at(out_of_band, 10, 13) == pytest.approx(20.0, rel=1e-4)
    import eventdc.models.heads as heads
    assert heads.move_points.__name__ == "move_points"  # put back


def test_the_events_share_table_pairs_each_model_with_its_twin(design, tmp_path, monkeypatch):
    import json

    monkeypatch.setattr(design, "RESULTS", tmp_path)
    monkeypatch.setattr(design, "VAL3_DATA", tmp_path / "absent")
    assert design._probe_lines() == []
    model, twin = design.VAL3_TWINS[4]
    for run, lfd in ((model, 2850.0), (twin, 3000.0)):
        scores = {"sha256": "0" * 64, "samples": 800, "lidar_fov": 2500.0, "lidar_fov_dynamic": lfd, "dynamic": 3000.0,
                  "static": 4000.0}
        (tmp_path / f"{run}.val3.json").write_text(json.dumps(scores))
        probe = {mode: {k: v for k, v in scores.items() if k in design.REGIONS} for mode in design.DISPLACEMENTS}
        probe["displacement"] = {r: {"epe_px": 1.0, "zero_predictor_px": 1.6, "slope": 0.4, "points": 10}
                                 for r in ("moving", "other")}
        (tmp_path / f"{run}.deskew-probe-val3.json").write_text(json.dumps(probe))
    lines = design._probe_lines()
    assert f"| {model} | learned | 2500 | {2850:.0f} | 3000 | 4000 | 1.00 / 1.60 | 0.40 | 1.00 / 1.60 | 0.40 |" in lines
    row = next(line for line in lines if line.startswith(f"| {model} | {twin} |"))
    assert "| 2850 / 3000 / +5.0 % |" in row and "| 2500 / 2500 / +0.0 % |" in row


def test_the_moving_points_speeds_by_displacement_band(design):
    """A moving point displaced (3, 4) px, captured 20 ms before the image: 5 px, 2.5 px per 10 ms, in the
    4-8 px band; a point outside the motion mask and one displaced 0.2 px count nowhere."""
    import torch

    item = {"sparse": torch.zeros(1, 4, 4), "motion": torch.zeros(1, 4, 4), "sparse_time": torch.zeros(1, 4, 4),
            "lidar_motion": torch.zeros(2, 4, 4)}
    for (v, u), moving, d in (((0, 0), 1.0, (3.0, 4.0)), ((1, 1), 0.0, (3.0, 4.0)), ((2, 2), 1.0, (0.2, 0.0))):
        item["sparse"][0, v, u], item["motion"][0, v, u], item["sparse_time"][0, v, u] = 10.0, moving, -0.02
        item["lidar_motion"][:, v, u] = torch.tensor(d)
    speeds = design._moving_point_speeds(None, [item])
    assert [band["points"] for band in speeds.values()] == [0, 0, 1, 0]
    assert speeds["4-8 px"]["speed_px_per_10ms"] == pytest.approx([2.5] * 3)
    assert speeds["4-8 px"]["captured_ms_before"] == pytest.approx([20.0] * 3)
    assert "8 px or more" in speeds and speeds["8 px or more"]["speed_px_per_10ms"] is None


def test_a_confirmation_is_its_two_seeds_mean_against_the_shipped_model_and_ognidc(design, tmp_path, monkeypatch):
    import json

    monkeypatch.setattr(design, "RESULTS", tmp_path)
    runs = design.CONFIRMATIONS[17]

    def cache(name, fov, lfd, dyn):
        scores = {"sha256": "0" * 64, "samples": 800, "lidar_fov": fov, "lidar_fov_dynamic": lfd, "dynamic": dyn,
                  "static": 4000.0}
        (tmp_path / f"{name.replace(' ', '-')}.val3.json").write_text(json.dumps(scores))

    cache(runs[0], 2400.0, 3500.0, 3700.0)
    cache(runs[1], 2600.0, 3700.0, 3900.0)  # mean 2500 / 3600 / 3800
    cache("round5-shipped eventdc-tiny", 2525.0, 3600.0, 3800.0)  # -0.99 % / 0 / 0: rule (a)
    cache("ognidc-cpu", 2400.0, 4000.0, 4000.0)
    cache("ognidc-cpu.seed1", 2600.0, 4000.0, 4000.0)  # mean 2500 / 4000 / 4000
    [row] = design._confirmation_rows()
    assert row == (f"| 17 | {runs[0]} (two seeds) | 2500 | 3600 | 3800 | -1.0 % / +0.0 % / +0.0 % | adopt (a) | "
                   "+0.0 % / -10.0 % / -5.0 % |")
