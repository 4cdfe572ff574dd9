# EventDC with EfficientNet-B0 encoders (no pretrained weights) on semisyn: CPU setting for a 2-core machine.
# eventdc train --config configs/eventdc-effb0/semisyn-cpu.yaml
base: [../_base/cpu.yaml, ../_data/semisyn.yaml]
name: eventdc-effb0-semisyn-cpu
out_dir: runs/eventdc-effb0/semisyn-cpu
model: {name: eventdc-effb0}
data: {crop: [128, 256]}   # random 256x128 crops of the 1216x256 frames
