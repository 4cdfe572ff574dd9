# cpu-bench: baseline lpnet at CPU size.
# eventdc train --config configs/cpu-bench/lpnet-cpu.yaml
base: [_protocol.yaml]
name: cpu-bench-lpnet-cpu
out_dir: runs/cpu-bench/lpnet-cpu
model: {name: lpnet-cpu}
