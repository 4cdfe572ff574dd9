# cpu-bench: baseline nlspn at CPU size.
# eventdc train --config configs/cpu-bench/nlspn-cpu.yaml
base: [_protocol.yaml]
name: cpu-bench-nlspn-cpu
out_dir: runs/cpu-bench/nlspn-cpu
model: {name: nlspn-cpu}
