# cpu-bench: baseline dyspn at CPU size.
# eventdc train --config configs/cpu-bench/dyspn-cpu.yaml
base: [_protocol.yaml]
name: cpu-bench-dyspn-cpu
out_dir: runs/cpu-bench/dyspn-cpu
model: {name: dyspn-cpu}
