# cpu-bench: EventDC, real-time CPU variant (design round 17's frozen preset: round 5's learned deskew, which
# needs each LiDAR point's capture instant and which L_deskew trains against the engine's lidar_motion, and
# each pixel's mean event time and magnitude in the guidance).
# eventdc train --config configs/cpu-bench/eventdc-tiny.yaml
base: [_protocol.yaml]
name: cpu-bench-eventdc-tiny
out_dir: runs/cpu-bench/eventdc-tiny
data: {options: {point_times: true, lidar_motion: true}}
model: {name: eventdc-tiny}
loss: {w_deskew: 1.0}
