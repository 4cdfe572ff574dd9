# Design round 5: today's eventdc-tiny with the deskew (docs/model.md, "Deskew"): a per-pixel image
# velocity, trained against the data engine's lidar_motion (each return's image motion from its
# capture to the image instant), moves each LiDAR point by velocity x its sweep instant before the
# replacement and the motion fill. Why: design round 4's val scenes with the engine's exact deskew
# (design.py report, "deskew oracle") cut the shipped model's moving-object error without retraining.
base: [_protocol.yaml]
name: design-eventdc-tiny-deskew
out_dir: runs/design/eventdc-tiny-deskew
data: {options: {point_times: true, lidar_motion: true}}
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16}}
loss: {w_deskew: 0.1}
