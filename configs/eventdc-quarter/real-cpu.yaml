# EventDC with a quarter of the channels on real: CPU setting for a 2-core machine.
# eventdc train --config configs/eventdc-quarter/real-cpu.yaml
base: [../_base/cpu.yaml, ../_data/real.yaml]
name: eventdc-quarter-real-cpu
out_dir: runs/eventdc-quarter/real-cpu
model: {name: eventdc-quarter}
data: {crop: [128, 160]}   # random 160x128 crops of the 320x256 frames
