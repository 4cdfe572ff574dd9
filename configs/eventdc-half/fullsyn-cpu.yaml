# EventDC with half the channels on fullsyn-cpu: CPU setting for a 2-core machine.
# eventdc train --config configs/eventdc-half/fullsyn-cpu.yaml
base: [../_base/cpu.yaml, ../_data/fullsyn-cpu.yaml]
name: eventdc-half-fullsyn-cpu
out_dir: runs/eventdc-half/fullsyn-cpu
model: {name: eventdc-half}
data: {crop: null}   # full 256x128 frames
