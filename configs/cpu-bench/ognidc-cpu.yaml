# cpu-bench: baseline ognidc at CPU size.
# eventdc train --config configs/cpu-bench/ognidc-cpu.yaml
base: [_protocol.yaml]
name: cpu-bench-ognidc-cpu
out_dir: runs/cpu-bench/ognidc-cpu
model: {name: ognidc-cpu}
