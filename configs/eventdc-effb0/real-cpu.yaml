# EventDC with EfficientNet-B0 encoders (no pretrained weights) on real: CPU setting for a 2-core machine.
# eventdc train --config configs/eventdc-effb0/real-cpu.yaml
base: [../_base/cpu.yaml, ../_data/real.yaml]
name: eventdc-effb0-real-cpu
out_dir: runs/eventdc-effb0/real-cpu
model: {name: eventdc-effb0}
data: {crop: [128, 160]}   # random 160x128 crops of the 320x256 frames
