"""Regenerate docs/img/synth_*.png: one sample per preset and per lighting, with every output.

    .venv/bin/python docs/make_synth_figures.py

Each panel: RGB (true motion blur) | events (+-15 ms) | sparse LiDAR | GT depth | moving-object
mask | LiDAR misalignment (returns coloured by how far their surface point is, at the image
instant, from where they were projected: 0 px blue to >= 3 px red).
"""

from pathlib import Path

import cv2
import numpy as np

from eventdc.geometry import project_to_pixels
from eventdc.io import write_rgb
from eventdc.synth.config import make_config
from eventdc.synth.engine import SequenceEngine
from eventdc.viz import colorize_depth, colorize_sparse, compose_panel, event_frame_image

OUT = Path(__file__).resolve().parent / "img"
# (file stem, preset, overrides, seed, sequence, frame): chosen once, kept fixed so figures are reproducible.
FIGURES = [
    ("synth_fullsyn_day", "fullsyn", ["lighting=day", "ego_mode=driving"], 3, 0, 4),
    ("synth_fullsyn-cpu_day", "fullsyn-cpu", ["lighting=day", "ego_mode=driving"], 3, 0, 4),
    ("synth_real-like_day", "real-like", ["lighting=day", "ego_mode=driving"], 3, 0, 4),
    ("synth_fullsyn-cpu_dusk", "fullsyn-cpu", ["lighting=dusk", "ego_mode=driving"], 5, 1, 3),
    ("synth_fullsyn-cpu_night", "fullsyn-cpu", ["lighting=night", "ego_mode=driving"], 8, 2, 3),
    ("synth_fullsyn-cpu_handheld", "fullsyn-cpu", ["lighting=day", "ego_mode=handheld"], 7, 0, 3),
]


def misalignment_image(eng: SequenceEngine, t_us: int, shape: tuple[int, int]) -> np.ndarray:
    scan = eng.lidar.scan(t_us, np.random.default_rng(0))
    u, v, z = project_to_pixels(scan.points_cam, eng.K)
    ut, vt, _ = project_to_pixels(scan.true_cam, eng.K)
    ui, vi = np.floor(u + 0.5), np.floor(v + 0.5)
    H, W = shape
    ok = (z > 0) & (ui >= 0) & (ui < W) & (vi >= 0) & (vi < H)
    shift = np.clip(np.hypot(u - ut, v - vt)[ok] / 3.0, 0, 1)
    colour = cv2.applyColorMap(np.round(shift * 255).astype(np.uint8)[:, None], cv2.COLORMAP_JET)[:, 0, ::-1]
    img = np.zeros((H, W, 3), np.uint8)
    img[vi[ok].astype(int), ui[ok].astype(int)] = colour
    return img


def main() -> None:
    for stem, preset, overrides, seed, seq, frame in FIGURES:
        cfg = make_config(preset, overrides)
        eng = SequenceEngine(cfg, seed, seq, frame + 1)
        s = eng.sample(frame)
        st = s.stats
        tiles = [(f"RGB ({st['lighting']}, {st['ego_mode']})", s.rgb),
                 (f"events ({st['events']})", event_frame_image(s.events, cfg.height, cfg.width)),
                 (f"sparse ({100 * st['sparse_density']:.0f} %)", colorize_sparse(s.sparse)),
                 ("GT depth", colorize_depth(s.gt)),
                 (f"moving ({100 * st['dynamic_fraction']:.1f} %)", np.repeat(s.motion[..., None], 3, axis=2)),
                 ("LiDAR shift 0-3 px", misalignment_image(eng, s.timestamp_us, s.gt.shape))]
        panel = compose_panel(tiles, columns=3)
        write_rgb(OUT / f"{stem}.png", panel)
        print(f"wrote {OUT / f'{stem}.png'}: {st}")


if __name__ == "__main__":
    main()
