# cpu-bench: ablation: no event input (RGB-D only).
# eventdc train --config configs/cpu-bench/eventdc-tiny-no-events.yaml
base: [eventdc-tiny.yaml]  # its data and loss; the model differs
name: cpu-bench-eventdc-tiny-no-events
out_dir: runs/cpu-bench/eventdc-tiny-no-events
model: {name: eventdc-tiny, overrides: {use_events: false}}
