# cpu-bench: EventDC, real-time CPU variant (design round 27's frozen preset: round 17's model, i.e. round 5's
# learned deskew, which needs each LiDAR point's capture instant and which L_deskew trains against the engine's
# lidar_motion, and each pixel's mean event time and magnitude in the guidance; with L_deskew weighted 0.3 instead of 1,
# which traded 2.2 % on lidar_fov for 2.6-2.7 % on the moving objects on val3 at 8000 steps, BENCHMARKS.md "Design round 27").
# eventdc train --config configs/cpu-bench/eventdc-tiny.yaml
base: [_protocol.yaml]
name: cpu-bench-eventdc-tiny
out_dir: runs/cpu-bench/eventdc-tiny
data: {options: {point_times: true, lidar_motion: true}}
model: {name: eventdc-tiny}
loss: {w_deskew: 0.3}
