# cpu-bench: baseline s2d at CPU size.
# eventdc train --config configs/cpu-bench/s2d-cpu.yaml
base: [_protocol.yaml]
name: cpu-bench-s2d-cpu
out_dir: runs/cpu-bench/s2d-cpu
model: {name: s2d-cpu}
