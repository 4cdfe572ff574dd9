# EventDC with half the channels on semisyn: CPU setting for a 2-core machine.
# eventdc train --config configs/eventdc-half/semisyn-cpu.yaml
base: [../_base/cpu.yaml, ../_data/semisyn.yaml]
name: eventdc-half-semisyn-cpu
out_dir: runs/eventdc-half/semisyn-cpu
model: {name: eventdc-half}
data: {crop: [128, 256]}   # random 256x128 crops of the 1216x256 frames
