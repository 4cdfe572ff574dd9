"""``make demo``: the smallest end-to-end path that exists today.

1. Generate a toy dynamic scene (moving box, motion blur, LiDAR latency, simulated events) and write
   it in the eventdc layout.
2. Read it back through the torch Dataset (voxel-grid events).
3. Complete depth with the non-learned nearest-neighbour baseline.
4. Save predictions as uint16 PNGs, score them with ``eventdc metrics``' code per region, and write
   a panel (RGB | events | sparse | prediction | GT | error).
"""

from __future__ import annotations

from pathlib import Path

from tqdm import tqdm

from eventdc.datasets import EventDCDataset
from eventdc.io import write_depth, write_mask
from eventdc.metrics import markdown_table, score_folders, write_json
from eventdc.models.baselines import nearest_fill
from eventdc.synth.toy import write_toy_dataset
from eventdc.viz import depth_panel, write_panel


def run_demo(out: Path, num_frames: int = 6) -> dict:
    data = out / "data"
    print(f"[1/4] generating a toy dynamic scene in {data}")
    write_toy_dataset(data, num_frames=num_frames)
    dataset = EventDCDataset(data, "test", representation="voxel")
    pred_dir, gt_dir, motion_dir = out / "pred", out / "gt", out / "motion"
    print(f"[2/4] completing {len(dataset)} samples with the nearest-neighbour baseline")
    panel = None
    for i in tqdm(range(len(dataset)), desc="complete", unit=" samples"):
        raw = dataset.raw(i)
        voxels = dataset[i]["events"]  # the 5-bin voxel grid the learned models will consume
        if i == 0:
            print(f"      event voxel grid {tuple(voxels.shape)}, {int((voxels != 0).sum())} non-zero cells")
        pred = nearest_fill(raw["sparse"])
        name = f"{raw['sequence']}/{raw['index']:06d}.png"
        write_depth(pred_dir / name, pred)
        write_depth(gt_dir / name, raw["gt"])
        write_mask(motion_dir / name, (raw["motion"] > 0).astype("uint8") * 255)
        if panel is None:
            panel = depth_panel(raw["rgb"], raw["events"], raw["sparse"], pred, raw["gt"])
    print("[3/4] scoring (per image, then averaged; regions all / dynamic / static)")
    results = score_folders(pred_dir, gt_dir, motion_dir)
    print(markdown_table(results))
    write_json(out / "metrics.json", results)
    write_panel(out / "panel.png", panel)
    print(f"[4/4] wrote {out / 'metrics.json'} and {out / 'panel.png'}")
    return results
