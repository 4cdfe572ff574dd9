"""How much of the moving-object error is the LiDAR's misalignment? (cpu-bench v2's val split only.)

    python benchmarks/misalignment.py [--runs eventdc-tiny eventdc-tiny-no-events cspn-cpu] [--split val]

Scores each run's final weights (``runs/cpu-bench/RUN/checkpoints/last.pt``) on the split, GT to
80 m: with the sparse input as recorded; with its misaligned points dropped (a point whose depth
differs from the GT at its pixel by more than max(0.5 m, 5 %)); with every point set to the GT at
its pixel (a LiDAR without misalignment); and with the events zeroed (the no-events twin must not move).
Prints the share of misaligned points on moving objects and elsewhere, and the table.

If an aligned LiDAR barely improves the moving objects, the misalignment is not what limits them,
and events can only help there through the blur and the object boundaries; if zeroing the events
barely changes a model, it has learned to do without them.
"""

from __future__ import annotations

import argparse
import datetime
from pathlib import Path

import torch

from eventdc.losses import misaligned_points
from eventdc.runtime.device import cpu_name

ROOT = Path(__file__).resolve().parents[1]
RUNS = ROOT / "runs" / "cpu-bench"
DATA = ROOT / "data" / "cpu-bench" / "fullsyn-cpu"
REGIONS = ("lidar_fov", "lidar_fov_dynamic", "dynamic", "static")
MAX_DEPTH_M = 80.0


def drop_misaligned(item: dict) -> dict:
    s = item["sparse"]
    return {"sparse": torch.where(misaligned_points(s, item["gt"]), torch.zeros_like(s), s)}


def aligned(item: dict) -> dict:
    """Every point at the GT depth of its pixel (points without GT are kept as they are)."""
    s, gt = item["sparse"], item["gt"]
    return {"sparse": torch.where((s > 0) & (gt > 0), gt, s)}


def events_zeroed(item: dict) -> dict:
    """No event anywhere (a model that uses its events should get worse)."""
    return {"events": torch.zeros_like(item["events"])}


VARIANTS = {"as recorded": None, "misaligned points dropped": drop_misaligned, "aligned (sparse = GT)": aligned,
            "events zeroed": events_zeroed}


class ItemVariant:
    """The items of ``items`` with the entries that ``change(item)`` returns replaced."""

    def __init__(self, items: list[dict], change, layout):
        self.items, self.change, self.layout = items, change, layout

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, index: int) -> dict:
        item = self.items[index]
        return item if self.change is None else {**item, **self.change(item)}


def point_shares(items: list[dict]) -> dict[str, float]:
    """Share (%) of the sparse points with GT that are misaligned, on moving objects and elsewhere."""
    counts = {"moving": [0, 0], "static": [0, 0]}
    for item in items:
        has = (item["sparse"] > 0) & (item["gt"] > 0) & (item["gt"] <= MAX_DEPTH_M)
        off = misaligned_points(item["sparse"], item["gt"]) & has
        moving = item["motion"] > 0
        for name, region in (("moving", moving), ("static", ~moving)):
            counts[name][0] += int((off & region).sum())
            counts[name][1] += int((has & region).sum())
    return {k: 100.0 * a / max(1, b) for k, (a, b) in counts.items()}


def main(argv: list[str] | None = None) -> None:
    from eventdc.runtime.data import build_eval_dataset
    from eventdc.runtime.scoring import evaluate, load_method

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", nargs="+", default=["eventdc-tiny", "eventdc-tiny-no-events", "cspn-cpu"])
    p.add_argument("--split", default="val", help="never the test split while designing (default val)")
    p.add_argument("--data", default=str(DATA))
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    cache: dict[str, tuple[list[dict], object]] = {}
    rows, shares = [], None
    for run in args.runs:
        method = load_method(str(RUNS / run / "checkpoints" / "last.pt"))
        key = repr(sorted(method.data_config.items()))
        if key not in cache:
            dataset = build_eval_dataset(args.data, args.split, method.data_config)
            cache[key] = ([dataset[i] for i in range(len(dataset))], getattr(dataset, "layout", None))
        items, layout = cache[key]
        shares = shares or point_shares(items)
        for variant, change in VARIANTS.items():
            res = evaluate(method.model, ItemVariant(items, change, layout), event_channels=method.event_channels,
                           max_depth=MAX_DEPTH_M, batch_size=4, progress=False)
            rows.append(f"| {run} | {variant} | " + " | ".join(f"{res[r]['rmse_mm']:.0f}" for r in REGIONS) + " |")
            print(rows[-1], flush=True)
    print(f"\n`python benchmarks/misalignment.py --runs {' '.join(args.runs)} --split {args.split}`, "
          f"{cpu_name()}, {datetime.date.today().isoformat()}; "
          f"{len(next(iter(cache.values()))[0])} {args.split} samples of {args.data}, GT to {MAX_DEPTH_M:.0f} m, "
          "RMSE in mm.\n")
    print(f"Misaligned sparse points (off the GT by more than max(0.5 m, 5 %)): {shares['moving']:.1f} % of those "
          f"on moving objects, {shares['static']:.1f} % of the others.\n")
    print("| run | sparse input | " + " | ".join(REGIONS) + " |")
    print("|---|---|" + "---|" * len(REGIONS))
    print("\n".join(rows))


if __name__ == "__main__":
    main()
