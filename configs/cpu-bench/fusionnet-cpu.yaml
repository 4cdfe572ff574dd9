# cpu-bench: baseline fusionnet at CPU size.
# eventdc train --config configs/cpu-bench/fusionnet-cpu.yaml
base: [_protocol.yaml]
name: cpu-bench-fusionnet-cpu
out_dir: runs/cpu-bench/fusionnet-cpu
model: {name: fusionnet-cpu}
