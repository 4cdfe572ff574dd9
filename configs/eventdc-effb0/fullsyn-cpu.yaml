# EventDC with EfficientNet-B0 encoders (no pretrained weights) on fullsyn-cpu: CPU setting for a 2-core machine.
# eventdc train --config configs/eventdc-effb0/fullsyn-cpu.yaml
base: [../_base/cpu.yaml, ../_data/fullsyn-cpu.yaml]
name: eventdc-effb0-fullsyn-cpu
out_dir: runs/eventdc-effb0/fullsyn-cpu
model: {name: eventdc-effb0}
data: {crop: null}   # full 256x128 frames
