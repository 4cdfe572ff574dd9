# EventDC at paper size (43.2 M in the paper) on fullsyn-cpu: CPU setting for a 2-core machine.
# eventdc train --config configs/eventdc/fullsyn-cpu.yaml
base: [../_base/cpu.yaml, ../_data/fullsyn-cpu.yaml]
name: eventdc-fullsyn-cpu
out_dir: runs/eventdc/fullsyn-cpu
model: {name: eventdc}
data: {crop: null}   # full 256x128 frames
