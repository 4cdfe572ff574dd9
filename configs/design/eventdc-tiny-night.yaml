# Design round 5 pilot: today's eventdc-tiny on night scenes only (25 ms exposure, dim, more event
# noise), where the shipped model leads its twin most on the val scenes: fullsyn-cpu's sequences
# 120-259 at night (benchmarks/design.py data), 120 for training, the val scenes (240-259) for
# validation. Compare with its no-events twin.
base: [_protocol.yaml]
name: design-eventdc-tiny-night
out_dir: runs/design/eventdc-tiny-night
data: {root: data/cpu-bench/fullsyn-cpu-night}
model: {name: eventdc-tiny}
