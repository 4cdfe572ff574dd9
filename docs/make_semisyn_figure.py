"""Regenerate docs/img/semisyn_slider_depth.png: the SemiSyn event path on real frames.

The real slider_depth DAVIS frames (25 Hz) go through exactly the code ``eventdc build semisyn``
runs per sample (``window_events``: DIS interpolation to <= 1 px, then the simulator, cut to
+-15 ms), and the SemiSyn radial blur is applied to the centre frame.

    .venv/bin/python docs/make_semisyn_figure.py
"""

from pathlib import Path

import cv2
import numpy as np

from eventdc.datasets.builders.semisyn import window_events
from eventdc.io import write_rgb
from eventdc.synth.blur import radial_blur
from eventdc.viz import compose_panel, event_frame_image

ROOT = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "slider_depth"
OUT = Path(__file__).resolve().parent / "img" / "semisyn_slider_depth.png"


def main() -> None:
    lines = [ln.split() for ln in (ROOT / "images.txt").read_text().splitlines() if ln.strip()]
    mid = len(lines) // 2
    picked = lines[mid - 1:mid + 2]
    stamps = np.array([round(float(t) * 1e6) for t, _ in picked], np.int64)
    frames = np.stack([cv2.imread(str(ROOT / p), cv2.IMREAD_GRAYSCALE) for _, p in picked]).astype(np.float32) / 255
    t = int(stamps[1])
    events = window_events(frames, stamps, t - 15000, t + 15000, max_px=1.0, preset="clean")
    grey = lambda f: np.repeat((np.clip(f, 0, 1) * 255).astype(np.uint8)[..., None], 3, 2)
    tiles = [(f"slider_depth frame {mid}", grey(frames[1])),
             ("SemiSyn radial blur 0.04 x 8", grey(radial_blur(frames[1], 0.04, 8))),
             ("SemiSyn events +-15 ms", event_frame_image(events))]
    write_rgb(OUT, compose_panel(tiles))
    print(f"wrote {OUT}: {len(events)} events in [{t - 15000}, {t + 15000}) us, "
          f"{int((events.p > 0).sum())} ON / {int((events.p < 0).sum())} OFF")


if __name__ == "__main__":
    main()
