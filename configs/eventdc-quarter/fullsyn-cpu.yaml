# EventDC with a quarter of the channels on fullsyn-cpu: CPU setting for a 2-core machine.
# eventdc train --config configs/eventdc-quarter/fullsyn-cpu.yaml
base: [../_base/cpu.yaml, ../_data/fullsyn-cpu.yaml]
name: eventdc-quarter-fullsyn-cpu
out_dir: runs/eventdc-quarter/fullsyn-cpu
model: {name: eventdc-quarter}
data: {crop: null}   # full 256x128 frames
