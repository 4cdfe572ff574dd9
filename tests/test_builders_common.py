"""Shared builder pieces: per-sample event windows, their merge, resume checks, split merging."""

import numpy as np
import pytest

from eventdc.datasets import DatasetWriter, EventDCLayout, make_meta
from eventdc.datasets.builders.common import EventWindowStore, check_resume, finish_dataset, sequence_done
from eventdc.errors import EventDCError
from eventdc.events.formats.dsec import DsecEventFile
from eventdc.events.stream import EventStream, concatenate


def test_overlapping_windows_merge_into_their_union(tmp_path, rng):
    n = 2000
    t = np.sort(rng.integers(0, 100_000, n))
    stream = EventStream.from_arrays(rng.integers(0, 8, n), rng.integers(0, 6, n), t, rng.integers(0, 2, n), 8, 6)
    windows = [(10_000, 40_000), (30_000, 60_000), (70_000, 80_000)]  # the first two overlap
    writer = DatasetWriter(tmp_path, make_meta("x", 8, 6)).sequence("s", np.eye(3))
    store = EventWindowStore(writer.dir)
    for i, (a, b) in enumerate(windows[::-1]):  # saved out of order on purpose
        store.save(2 - i, a, b, stream.slice_time(a, b))
    assert store.has(0) and not store.has(5)
    assert EventWindowStore(writer.dir).has(1)  # found again after a restart
    for i, (a, b) in enumerate(windows):
        writer.add_sample(i, np.zeros((6, 8, 3), np.uint8), np.zeros((6, 8)), np.zeros((6, 8)), (a + b) // 2)
    store.finish(writer, 8, 6)
    assert sequence_done(writer) and not store.dir.exists()
    expected = concatenate([stream.slice_time(10_000, 60_000), stream.slice_time(70_000, 80_000)])
    with DsecEventFile(writer.dir / "events.h5") as f:
        assert f.read_all() == expected


def test_check_resume_and_split_merge(tmp_path):
    seq_dir = tmp_path / "s"
    seq_dir.mkdir()
    check_resume(seq_dir, {"a": 1})
    check_resume(seq_dir, {"a": 1})
    with pytest.raises(EventDCError, match=r"\(a differ\)"):
        check_resume(seq_dir, {"a": 2})
    writer = DatasetWriter(tmp_path, make_meta("x", 8, 6))
    for name in ("s", "t"):
        seq = writer.sequence(name, np.eye(3))
        seq.add_sample(0, np.zeros((6, 8, 3), np.uint8), np.zeros((6, 8)), np.zeros((6, 8)), 5)
        seq.write_events(EventStream.empty(8, 6))
    finish_dataset(tmp_path, make_meta("x", 8, 6, generator={"s": 1}), "s", "train", ["s/000000"])
    finish_dataset(tmp_path, make_meta("x", 8, 6, generator={"t": 2}), "t", "val", ["t/000000"])
    layout = EventDCLayout(tmp_path)
    assert [r.key for r in layout.split("train")] == ["s/000000"] and [r.key for r in layout.split("val")] == ["t/000000"]
    assert layout.meta["generator"] == {"s": 1, "t": 2}
    # Moving a sequence to another split removes it from the old one.
    finish_dataset(tmp_path, make_meta("x", 8, 6, generator={"s": 1}), "s", "val", ["s/000000"])
    layout = EventDCLayout(tmp_path)
    assert layout.split("train") == [] and len(layout.split("val")) == 2
    with pytest.raises(EventDCError, match="width=8, this build 9"):
        finish_dataset(tmp_path, make_meta("x", 9, 6, generator={}), "u", "train", [])
