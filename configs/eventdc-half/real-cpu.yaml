# EventDC with half the channels on real: CPU setting for a 2-core machine.
# eventdc train --config configs/eventdc-half/real-cpu.yaml
base: [../_base/cpu.yaml, ../_data/real.yaml]
name: eventdc-half-real-cpu
out_dir: runs/eventdc-half/real-cpu
model: {name: eventdc-half}
data: {crop: [128, 160]}   # random 160x128 crops of the 320x256 frames
