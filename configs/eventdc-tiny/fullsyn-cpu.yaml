# eventdc-tiny, the real-time CPU variant on fullsyn-cpu: CPU setting for a 2-core machine.
# eventdc train --config configs/eventdc-tiny/fullsyn-cpu.yaml
base: [../_base/cpu.yaml, ../_data/fullsyn-cpu.yaml]
name: eventdc-tiny-fullsyn-cpu
out_dir: runs/eventdc-tiny/fullsyn-cpu
model: {name: eventdc-tiny}
data: {crop: null}   # full 256x128 frames
