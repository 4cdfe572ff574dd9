# cpu-bench: EventDC, real-time CPU variant (design round 5's frozen preset: the learned deskew needs each
# LiDAR point's capture instant, and L_deskew trains it against the engine's lidar_motion).
# eventdc train --config configs/cpu-bench/eventdc-tiny.yaml
base: [_protocol.yaml]
name: cpu-bench-eventdc-tiny
out_dir: runs/cpu-bench/eventdc-tiny
data: {options: {point_times: true, lidar_motion: true}}
model: {name: eventdc-tiny}
loss: {w_deskew: 1.0}
