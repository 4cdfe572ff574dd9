# cpu-bench: EventDC, mid-size CPU variant.
# eventdc train --config configs/cpu-bench/eventdc-small.yaml
base: [_protocol.yaml]
name: cpu-bench-eventdc-small
out_dir: runs/cpu-bench/eventdc-small
model: {name: eventdc-small}
