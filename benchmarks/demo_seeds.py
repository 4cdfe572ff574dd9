"""How much of ``make demo``'s moving-object ranking is the training seed (docs/pretrained.md).

    python benchmarks/demo_seeds.py [--out demo_out]

Scores the demo's own scenes (``eventdc demo``'s default folder under ``--out``, rendered if missing) through the
demo's code path (``evaluate_method``, per-image metrics averaged over the images) with every eventdc-tiny pair that
cpu-bench trained at a budget of 8000 steps or more (``runs/cpu-bench/eventdc-tiny[-no-events].stepsN[.seedS]``),
and with IP-Basic, the demo's best non-learned method. The seed-0 pair at 8000 steps is the shipped weights, so its
row equals the demo's table. Needs the trained runs (``benchmarks/cpu_bench.py train``); prints a Markdown table.
"""

from __future__ import annotations

import argparse
import datetime
import re
import tempfile
from pathlib import Path

import cpu_bench  # beside this file

REGIONS = ("dynamic", "lidar_fov_dynamic")
PAIR = re.compile(r"eventdc-tiny\.steps(\d+)(?:\.seed(\d+))?$")


def tiny_pairs(min_steps: int = 8000) -> list[tuple[str, str]]:
    """(eventdc-tiny run, its no-events twin) of every budget >= ``min_steps`` and seed where both have finished
    training (:func:`cpu_bench.finished`), by budget then seed."""
    pairs = []
    for path in cpu_bench.RUNS.glob("eventdc-tiny.steps*"):
        match = PAIR.match(path.name)
        twin = path.name.replace("eventdc-tiny", "eventdc-tiny-no-events", 1)
        if match and int(match[1]) >= min_steps and all(cpu_bench.finished(r) for r in (path.name, twin)):
            pairs.append(((int(match[1]), int(match[2] or 0)), path.name, twin))
    return [(run, twin) for _, run, twin in sorted(pairs)]


def main(argv: list[str] | None = None) -> None:
    from eventdc.demo import DEFAULT_FRAMES, DEFAULT_SEED, DEFAULT_SEQUENCES, render_scene
    from eventdc.runtime.device import cpu_name
    from eventdc.runtime.scoring import evaluate_method, load_method

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="demo_out", help="the demo's output folder (its scenes are reused)")
    args = p.parse_args(argv)
    pairs = tiny_pairs()
    if not pairs:
        raise SystemExit(f"no eventdc-tiny pair of 8000 steps or more with final weights under {cpu_bench.RUNS}")
    root = render_scene(Path(args.out), DEFAULT_SEED, DEFAULT_FRAMES, None, True, DEFAULT_SEQUENCES)
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        def score(method) -> dict:
            results = evaluate_method(method, root, "test", save_dir=Path(scratch) / method.label, progress=False)
            return {r: results[r]["rmse_mm"] for r in REGIONS}

        ipbasic = load_method(model="ipbasic-extrapolate")
        ipbasic.label = "ipbasic-extrapolate"
        reference = score(ipbasic)
        for run, twin in pairs:
            scores = []
            for name in (run, twin):
                method = load_method(str(cpu_bench.checkpoint_of(name)))
                method.label = name
                scores.append(score(method))
            tiny, without = scores
            cells = [f"{tiny[r]:.1f} / {without[r]:.1f} / {reference[r]:.1f}" for r in REGIONS]
            lowest = [("eventdc-tiny" if tiny[r] < min(without[r], reference[r]) else
                       "twin" if without[r] < reference[r] else "IP-Basic") for r in REGIONS]
            rows.append(f"| {run[len('eventdc-tiny'):]} | " + " | ".join(cells) + " | " + " | ".join(lowest) + " |")
    now = datetime.datetime.now(datetime.timezone.utc)
    print(f"`python benchmarks/demo_seeds.py`, {cpu_name()}, {now:%Y-%m-%d %H:%M} UTC; make demo's "
          f"{DEFAULT_SEQUENCES * DEFAULT_FRAMES} images, RMSE in mm, eventdc-tiny / its twin / IP-Basic\n")
    print("| run | " + " | ".join(REGIONS) + " | " + " | ".join(f"lowest on {r}" for r in REGIONS) + " |")
    print("|" + "---|" * (1 + 2 * len(REGIONS)))
    print("\n".join(rows))


if __name__ == "__main__":
    main()
