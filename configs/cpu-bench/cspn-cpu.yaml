# cpu-bench: baseline cspn at CPU size.
# eventdc train --config configs/cpu-bench/cspn-cpu.yaml
base: [_protocol.yaml]
name: cpu-bench-cspn-cpu
out_dir: runs/cpu-bench/cspn-cpu
model: {name: cspn-cpu}
