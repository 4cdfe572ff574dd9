"""Regenerate docs/img/slider_depth_events.png: the simulator on the real slider_depth frames.

    .venv/bin/python docs/make_slider_figure.py
"""

from pathlib import Path

import numpy as np

from eventdc.events.frames import load_frames
from eventdc.events import EventSimulator, concatenate, interpolate_frames, simulator_config
from eventdc.io import write_rgb
from eventdc.viz import compose_panel, event_frame_image

ROOT = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "slider_depth"
OUT = Path(__file__).resolve().parent / "img" / "slider_depth_events.png"


def simulate(frames, stamps, interpolate: bool):
    sim = EventSimulator(*frames.shape[1:], simulator_config("clean", pos_threshold=0.25, neg_threshold=0.25))
    samples = interpolate_frames(frames, stamps) if interpolate else zip(frames, stamps)
    return concatenate([sim.step(f, t) for f, t in samples])


def main() -> None:
    lines = [line.split() for line in (ROOT / "images.txt").read_text().splitlines()[:12]]
    stamps_file = OUT.parent / ".slider_stamps.txt"
    stamps_file.write_text("".join(f"{round(float(t) * 1e6)} {p.split('/')[-1]}\n" for t, p in lines))
    frames, stamps = load_frames(str(ROOT / "images"), str(stamps_file), 0)
    stamps_file.unlink()
    t9 = int(stamps[9])
    grey = (np.clip(frames[9], 0, 1) * 255).astype(np.uint8)
    tiles = [("slider_depth frame 9", np.repeat(grey[..., None], 3, 2))]
    for interpolate, label in ((True, "events +-15 ms, DIS-interpolated"), (False, "events +-15 ms, no interpolation")):
        tiles.append((label, event_frame_image(simulate(frames, stamps, interpolate).window(t9, 15_000))))
    write_rgb(OUT, compose_panel(tiles))
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
