# EventDC with a quarter of the channels on semisyn: CPU setting for a 2-core machine.
# eventdc train --config configs/eventdc-quarter/semisyn-cpu.yaml
base: [../_base/cpu.yaml, ../_data/semisyn.yaml]
name: eventdc-quarter-semisyn-cpu
out_dir: runs/eventdc-quarter/semisyn-cpu
model: {name: eventdc-quarter}
data: {crop: [128, 256]}   # random 256x128 crops of the 1216x256 frames
