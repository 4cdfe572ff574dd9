# cpu-bench: baseline rignet at CPU size.
# eventdc train --config configs/cpu-bench/rignet-cpu.yaml
base: [_protocol.yaml]
name: cpu-bench-rignet-cpu
out_dir: runs/cpu-bench/rignet-cpu
model: {name: rignet-cpu}
