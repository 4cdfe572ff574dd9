# eventdc-tiny on the same scenes with the events of the LiDAR sweep's instants (event_window=sweep)
# instead of the frame-centred +-15 ms: data from `python benchmarks/design.py data`.
base: [_protocol.yaml]
name: design-eventdc-tiny-sweep
out_dir: runs/design/eventdc-tiny-sweep
data: {root: data/cpu-bench/fullsyn-cpu-sweep}
model: {name: eventdc-tiny, overrides: {motion_fill: 0}}
