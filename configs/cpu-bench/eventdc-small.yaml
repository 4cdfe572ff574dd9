# cpu-bench: EventDC, mid-size CPU variant, with eventdc-tiny's motion fill, learned deskew and viewing rays
# (taken after design round 6 from configs/design/eventdc-small-deskew-rays.yaml, whose run this is).
# eventdc train --config configs/cpu-bench/eventdc-small.yaml
base: [_protocol.yaml]
name: cpu-bench-eventdc-small
out_dir: runs/cpu-bench/eventdc-small
data: {options: {point_times: true, lidar_motion: true}}
model: {name: eventdc-small}
loss: {w_deskew: 1.0}
