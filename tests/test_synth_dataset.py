"""``eventdc synth``: layout, determinism across workers and shards, resume, merge, refusals."""

import shutil
from pathlib import Path

import numpy as np
import pytest

from eventdc.cli import main
from eventdc.datasets.layout import EventDCLayout
from eventdc.errors import EventDCError
from eventdc.io import read_yaml, write_yaml
from eventdc.synth import dataset as synth_dataset
from eventdc.synth.dataset import generate_dataset, merge_datasets, parse_shard

TINY = ["width=64", "height=32", "lidar_columns=512", "max_renders=12"]


def run(out, *extra, seed=0, sequences=2, frames=2):
    argv = ["synth", "--out", str(out), "--sequences", str(sequences), "--frames-per-seq", str(frames),
            "--seed", str(seed), "--quiet", *extra, *TINY]
    return main(argv)


def tree_bytes(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("synth") / "ref"
    assert run(out) == 0
    return out


def test_cli_writes_a_finished_readable_dataset(reference):
    layout = EventDCLayout(reference)
    assert layout.size == (64, 32)
    assert layout.sequences() == ["seq_00000", "seq_00001"]
    refs = layout.split("all")
    assert len(refs) == 4
    # 2 sequences: one for train, one for test, none for val (a sample is never in two splits).
    assert [len(layout.split(k)) for k in ("train", "val", "test")] == [2, 0, 2]
    assert {r.sequence for r in layout.split("train")} == {"seq_00000"} and {r.sequence for r in layout.split("test")} == {"seq_00001"}
    sample = layout.read_sample(refs[1])
    assert sample["rgb"].shape == (32, 64, 3) and sample["gt"].shape == (32, 64)
    assert (sample["gt"] > 0).any() and (sample["sparse"] > 0).any() and len(sample["events"]) > 0
    assert sample["motion"] is not None
    assert (reference / "seq_00000" / "instance" / "000001.png").is_file()
    gen = layout.meta["generator"]
    assert gen["seed"] == 0 and gen["config"]["width"] == 64 and gen["preset"] == "fullsyn-cpu"
    assert read_yaml(reference / "synth.yaml") == gen
    assert not list(reference.rglob(".events"))  # event parts are gone once events.h5 is written
    K = layout.calib("seq_00000")["K"]
    assert K[0, 0] == pytest.approx(32.0) and K[0, 2] == pytest.approx(31.5)
    # calib.yaml records the sweep, so the reader gives each LiDAR point its instant (tests/test_synth.py
    # checks the instants against the engine's column times).
    assert read_yaml(reference / "seq_00000" / "calib.yaml")["lidar_sweep"] == {"rate_hz": 10.0, "latency_us": 10000.0}
    assert np.array_equal(layout.read_sample(refs[1], point_times=True)["sparse_time"] != 0, sample["sparse"] > 0)


def test_datasets_written_before_calib_had_the_sweep_take_it_from_synth_yaml(reference, tmp_path):
    old = tmp_path / "old"
    shutil.copytree(reference, old)
    for calib in old.glob("seq_*/calib.yaml"):
        data = read_yaml(calib)
        del data["lidar_sweep"]
        write_yaml(calib, data)
    ref = EventDCLayout(reference).split("all")[1]
    np.testing.assert_array_equal(EventDCLayout(old).read_sample(ref, point_times=True)["sparse_time"],
                                  EventDCLayout(reference).read_sample(ref, point_times=True)["sparse_time"])


def test_same_bytes_with_two_workers_and_with_shards(reference, tmp_path):
    assert run(tmp_path / "w2", "--workers", "2") == 0
    assert tree_bytes(tmp_path / "w2") == tree_bytes(reference)
    # Shards into one shared folder: the last one to finish completes the dataset.
    assert run(tmp_path / "shared", "--shard", "1/2") == 0
    assert not (tmp_path / "shared" / "meta.yaml").exists()
    assert run(tmp_path / "shared", "--shard", "0/2") == 0
    assert tree_bytes(tmp_path / "shared") == tree_bytes(reference)
    # Shards on "different machines" (folders), merged.
    assert run(tmp_path / "a", "--shard", "0/2") == 0 and run(tmp_path / "b", "--shard", "1/2") == 0
    assert main(["synth-merge", "--out", str(tmp_path / "merged"), str(tmp_path / "a"), str(tmp_path / "b")]) == 0
    assert tree_bytes(tmp_path / "merged") == tree_bytes(reference)


def test_resume_after_a_kill_keeps_written_samples_and_gives_the_same_bytes(reference, tmp_path, monkeypatch):
    out = tmp_path / "killed"
    real = synth_dataset._render_task
    calls = {"n": 0}

    def dying(task):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(task)

    monkeypatch.setattr(synth_dataset, "_render_task", dying)
    assert run(out) == 130
    assert not (out / "meta.yaml").exists()
    kept = {p: p.stat().st_mtime_ns for p in (out / "seq_00000").rglob("*.png")}
    assert len(kept) == 2 * 6  # both samples of sequence 0: rgb, sparse, gt, motion, instance, lidar_motion
    monkeypatch.setattr(synth_dataset, "_render_task", real)
    counts = generate_dataset(out, "fullsyn-cpu", TINY, 2, 2, 0, progress=False)
    assert counts == {"written": 2, "skipped": 2, "finished": 1}
    assert {p: p.stat().st_mtime_ns for p in kept} == kept  # nothing already written is rewritten
    assert tree_bytes(out) == tree_bytes(reference)
    again = generate_dataset(out, "fullsyn-cpu", TINY, 2, 2, 0, progress=False)
    assert again == {"written": 0, "skipped": 4, "finished": 1}


def test_refusals(reference, tmp_path, capsys):
    before = tree_bytes(reference)
    assert run(reference, seed=1) == 2
    err = capsys.readouterr().err
    assert "holds a different dataset" in err and "seed: 0 there, 1 asked" in err
    assert main(["synth", "--out", str(reference), "--sequences", "2", "--frames-per-seq", "2", "--quiet", *TINY,
                 "hfov_deg=60"]) == 2
    assert "config.hfov_deg" in capsys.readouterr().err
    assert tree_bytes(reference) == before
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    assert run(foreign) == 2
    assert "holds something else" in capsys.readouterr().err
    assert sorted(p.name for p in foreign.iterdir()) == ["notes.txt"]
    assert main(["synth", "--out", str(tmp_path / "x"), "--preset", "fullsyn-gpu"]) == 2
    assert "unknown preset 'fullsyn-gpu'" in capsys.readouterr().err
    assert run(tmp_path / "y", "lidar_modle=vlp-16") == 2
    err = capsys.readouterr().err
    assert "unknown key 'lidar_modle' (did you mean lidar_model" in err
    assert run(tmp_path / "z", "width") == 2
    assert "expected key=value" in capsys.readouterr().err
    for bad in ("2/2", "a/b", "1", "-1/2", "0/0"):
        with pytest.raises(EventDCError, match="--shard must be i/n"):
            parse_shard(bad)
    assert run(tmp_path / "s", "--shard", "3/2") == 2
    assert not (tmp_path / "y").exists() and not (tmp_path / "s").exists()


def test_merge_refuses_mixed_parameters(reference, tmp_path):
    assert run(tmp_path / "other", seed=5, sequences=1, frames=1) == 0
    with pytest.raises(EventDCError, match="other parameters"):
        merge_datasets(tmp_path / "m", [reference, tmp_path / "other"])
    with pytest.raises(EventDCError, match="not a folder written by"):
        merge_datasets(tmp_path / "m", [tmp_path])


def test_splits_hold_whole_sequences():
    splits = synth_dataset._splits([f"s{i}" for i in range(10)], 3)
    assert [len(splits[k]) for k in ("train", "val", "test")] == [24, 3, 3]
    seqs = {k: {key.split("/")[0] for key in v} for k, v in splits.items()}
    assert not (seqs["train"] & seqs["val"]) and not (seqs["val"] & seqs["test"])
    assert np.all([key.endswith(("000000", "000001", "000002")) for key in splits["test"]])


def test_first_sequence_rerenders_the_same_scenes_and_split_counts_are_honoured(reference, tmp_path):
    # Sequence 1 alone, as the test split of its own folder: the same bytes as in the reference.
    assert run(tmp_path / "late", "--first-sequence", "1", "--val-sequences", "0", "--test-sequences", "1",
               sequences=1) == 0
    layout = EventDCLayout(tmp_path / "late")
    assert layout.sequences() == ["seq_00001"]
    assert layout.split("test") == EventDCLayout(reference).split("all")[2:] and layout.split("train") == []
    ref_files, late_files = tree_bytes(reference / "seq_00001"), tree_bytes(tmp_path / "late" / "seq_00001")
    assert late_files == ref_files
    splits = synth_dataset._splits([f"s{i}" for i in range(10)], 2, val=1, test=4)
    assert [len(splits[k]) for k in ("train", "val", "test")] == [10, 2, 8]
    with pytest.raises(EventDCError, match="leave at most"):
        synth_dataset._splits([f"s{i}" for i in range(3)], 2, val=2, test=2)
    assert run(tmp_path / "bad", "--first-sequence", "-1") == 2


def test_small_sets_never_share_samples_between_splits_and_say_which_split_is_empty(tmp_path, capsys):
    for n in range(1, 12):
        splits = synth_dataset._splits([f"s{i}" for i in range(n)], 2)
        keys = [k for v in splits.values() for k in v]
        assert len(keys) == len(set(keys)) == 2 * n and splits["train"], n
    assert synth_dataset.split_counts(1) == {"train": 1, "val": 0, "test": 0}
    assert synth_dataset.split_counts(2) == {"train": 1, "val": 0, "test": 1}
    assert synth_dataset.split_counts(3) == {"train": 1, "val": 1, "test": 1}
    assert "the val and test splits are empty" in synth_dataset.empty_split_warning(1, None, None)
    assert synth_dataset.empty_split_warning(2, 0, None) is None  # asked for: no warning
    assert synth_dataset.empty_split_warning(3, None, None) is None
    assert run(tmp_path / "one", sequences=1, frames=1) == 0
    captured = capsys.readouterr()
    assert "warning:" in captured.err and "the val and test splits are empty (train 1, val 0, test 0" in captured.err
    assert "(sequences: train 1, val 0, test 0)" in captured.out
    assert [len(EventDCLayout(tmp_path / "one").split(k)) for k in ("train", "val", "test")] == [1, 0, 0]


def test_a_folder_of_another_engine_version_is_refused(reference, tmp_path, capsys):
    old = tmp_path / "old"
    old.mkdir()
    params = read_yaml(reference / "synth.yaml")
    write_yaml(old / "synth.yaml", {**params, "engine_version": params["engine_version"] - 1})
    assert run(old) == 2
    assert f"written by engine version {params['engine_version'] - 1}" in capsys.readouterr().err


def test_sweep_event_window_reaches_the_readers(tmp_path):
    # The LiDAR columns' instants: 10 ms latency, 90 deg of a 10 Hz turn (25 ms) centred on it.
    assert run(tmp_path / "sweep", "event_window=sweep", sequences=1, frames=2) == 0
    layout = EventDCLayout(tmp_path / "sweep")
    assert layout.meta["event_window_us"] == [-22500, 2500]
    assert "sweep window" in layout.meta["sensors"]["events"]
    for ref in layout.split("all"):
        sample = layout.read_sample(ref)
        t, ev = sample["timestamp_us"], sample["events"]
        assert len(ev) > 0 and ev.t.min() >= t - 22500 and ev.t.max() <= t + 2500
