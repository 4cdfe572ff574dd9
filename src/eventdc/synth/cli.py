"""``eventdc synth``: generate, resume and merge engine datasets (docs/synth.md)."""

from __future__ import annotations

from eventdc.checks import nonneg_int, positive_int


def _cmd_generate(args) -> int:
    from eventdc.io import check_output
    from eventdc.synth.config import make_config
    from eventdc.synth.dataset import generate_dataset, split_counts

    make_config(args.preset, args.overrides)  # a bad preset or key fails before anything is written
    check_output(args.out, "--out", folder=True, protect=False)  # a rerun resumes the same dataset
    counts = generate_dataset(args.out, args.preset, args.overrides, args.sequences, args.frames_per_seq, args.seed,
                              args.workers, args.shard, progress=not args.quiet, first_sequence=args.first_sequence,
                              val_sequences=args.val_sequences, test_sequences=args.test_sequences)
    state = "finished" if counts["finished"] else "not finished yet (other shards pending)"
    splits = split_counts(args.sequences, args.val_sequences, args.test_sequences)
    print(f"{args.out}: {counts['written']} samples written, {counts['skipped']} already there; dataset {state} "
          f"(sequences: {', '.join(f'{k} {v}' for k, v in splits.items())})")
    return 0


def _cmd_merge(args) -> int:
    from eventdc.io import check_output
    from eventdc.synth.dataset import merge_datasets

    check_output(args.out, "--out", folder=True, datasets={f"SOURCE {i + 1}": s for i, s in enumerate(args.sources)},
                 protect=False)  # merging into it again adds what is missing
    counts = merge_datasets(args.out, args.sources)
    state = "finished" if counts["finished"] else "still missing sequences"
    print(f"{args.out}: {counts['copied']} sequences copied, {counts['skipped']} already there; dataset {state}")
    return 0


def describe(cfg) -> str:
    """A preset's sensors in one line: size, LiDAR, events and their window, blur."""
    from eventdc.synth.config import event_window_offsets
    from eventdc.synth.dataset import blur_description
    from eventdc.synth.lidars import LIDAR_COLUMNS

    lo, hi = event_window_offsets(cfg)
    beams = f", {cfg.lidar_beams_keep} beams kept" if cfg.lidar_beams_keep else ""
    return (f"{cfg.width}x{cfg.height}, {cfg.lidar_model} ({cfg.lidar_columns or LIDAR_COLUMNS[cfg.lidar_model]} "
            f"columns{beams}, latency {cfg.lidar_latency_us / 1000:g} ms), events {cfg.event_preset} in "
            f"[t{lo:+d}, t{hi:+d}] us ({cfg.event_window}), {blur_description(cfg)}")


def _cmd_presets(args) -> int:
    from dataclasses import asdict

    from eventdc.synth.config import DEFAULT_PRESET, PRESETS

    base = asdict(PRESETS[DEFAULT_PRESET])
    for name, cfg in PRESETS.items():
        changed = {k: v for k, v in asdict(cfg).items() if v != base[k]} if name != DEFAULT_PRESET else {}
        print(f"{name}{' (default)' if name == DEFAULT_PRESET else ''}: {describe(cfg)}; "
              + (f"keys other than {DEFAULT_PRESET}'s: " + ", ".join(f"{k}={v}" for k, v in changed.items())
                 if changed else "the keys below"))
    print("keys: " + ", ".join(f"{k}={v}" for k, v in base.items()))
    return 0


def add_parser(subparsers) -> None:
    """Register ``eventdc synth`` (generation), ``eventdc synth-merge`` and ``eventdc synth-presets``."""
    from eventdc.synth.config import DEFAULT_PRESET, PRESETS

    p = subparsers.add_parser("synth", description="Generate a dataset in the eventdc layout (docs/synth.md). "
                              "Deterministic, resumable, shardable. See also 'eventdc synth-merge' and "
                              "'eventdc synth-presets'.")
    p.add_argument("--preset", default=DEFAULT_PRESET, help=f"{', '.join(PRESETS)} (default {DEFAULT_PRESET})")
    p.add_argument("--out", required=True, help="output folder (created; resumed if it holds the same dataset)")
    p.add_argument("--sequences", type=positive_int, default=1, help="sequences (scenes) in all (default 1)")
    p.add_argument("--frames-per-seq", type=positive_int, default=10, help="samples per sequence (default 10)")
    p.add_argument("--seed", type=nonneg_int, default=0, help="dataset seed: every scene follows from it (default 0)")
    p.add_argument("--first-sequence", type=nonneg_int, default=0,
                   help="make sequences K.. of the seed (same scenes as in a folder that starts at 0)")
    p.add_argument("--val-sequences", type=nonneg_int, help="whole sequences in the val split (default ~10 %%)")
    p.add_argument("--test-sequences", type=nonneg_int,
                   help="whole sequences, the last ones, in the test split (default ~10 %%)")
    p.add_argument("--workers", type=positive_int, default=1, help="processes (results do not depend on it)")
    p.add_argument("--shard", help="i/n: make sequences i, i+n, ... only (run the n shards anywhere, then merge)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("overrides", nargs="*", metavar="key=value",
                   help="config overrides, anywhere after 'synth' ('eventdc synth-presets' lists the keys)")
    p.set_defaults(func=_cmd_generate)
    # Separate commands, not sub-commands of synth, whose free key=value arguments would swallow them.
    m = subparsers.add_parser("synth-merge")
    m.add_argument("--out", required=True, help="the merged dataset folder (created; a rerun adds what is missing)")
    m.add_argument("sources", nargs="+", metavar="SOURCE", help="shard folders written by 'eventdc synth --shard'")
    m.set_defaults(func=_cmd_merge)
    q = subparsers.add_parser("synth-presets")
    q.set_defaults(func=_cmd_presets)
