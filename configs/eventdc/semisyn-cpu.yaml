# EventDC at paper size (43.2 M in the paper) on semisyn: CPU setting for a 2-core machine.
# eventdc train --config configs/eventdc/semisyn-cpu.yaml
base: [../_base/cpu.yaml, ../_data/semisyn.yaml]
name: eventdc-semisyn-cpu
out_dir: runs/eventdc/semisyn-cpu
model: {name: eventdc}
data: {crop: [128, 256]}   # random 256x128 crops of the 1216x256 frames
