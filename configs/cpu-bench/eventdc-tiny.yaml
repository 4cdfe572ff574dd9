# cpu-bench: EventDC, real-time CPU variant.
# eventdc train --config configs/cpu-bench/eventdc-tiny.yaml
base: [_protocol.yaml]
name: cpu-bench-eventdc-tiny
out_dir: runs/cpu-bench/eventdc-tiny
model: {name: eventdc-tiny}
