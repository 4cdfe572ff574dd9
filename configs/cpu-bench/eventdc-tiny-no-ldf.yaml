# cpu-bench: ablation: LDF off.
# eventdc train --config configs/cpu-bench/eventdc-tiny-no-ldf.yaml
base: [eventdc-tiny.yaml]  # its data and loss; the model differs
name: cpu-bench-eventdc-tiny-no-ldf
out_dir: runs/cpu-bench/eventdc-tiny-no-ldf
model: {name: eventdc-tiny, overrides: {ldf: false}}
