# cpu-bench: control: events as input channels, no EMA or LDF.
# eventdc train --config configs/cpu-bench/eventdc-tiny-early-fusion.yaml
base: [eventdc-tiny.yaml]  # its data and loss; the model differs
name: cpu-bench-eventdc-tiny-early-fusion
out_dir: runs/cpu-bench/eventdc-tiny-early-fusion
model: {name: eventdc-tiny, overrides: {event_fusion: early, ema: false, ldf: false}}
