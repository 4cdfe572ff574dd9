# EventDC at paper size (43.2 M in the paper) on real: CPU setting for a 2-core machine.
# eventdc train --config configs/eventdc/real-cpu.yaml
base: [../_base/cpu.yaml, ../_data/real.yaml]
name: eventdc-real-cpu
out_dir: runs/eventdc/real-cpu
model: {name: eventdc}
data: {crop: [128, 160]}   # random 160x128 crops of the 320x256 frames
