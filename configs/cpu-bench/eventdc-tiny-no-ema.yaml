# cpu-bench: ablation: EMA off.
# eventdc train --config configs/cpu-bench/eventdc-tiny-no-ema.yaml
base: [eventdc-tiny.yaml]  # its data and loss; the model differs
name: cpu-bench-eventdc-tiny-no-ema
out_dir: runs/cpu-bench/eventdc-tiny-no-ema
model: {name: eventdc-tiny, overrides: {ema: false}}
