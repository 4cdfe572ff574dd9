# Design round 4 pilot: today's eventdc-tiny on scenes where a road user's class and place do not say
# whether it moves (half the pedestrians stand where others walk, half the oncoming vehicles stand in
# their lane): fullsyn-cpu's sequences 120-259 with those knobs (benchmarks/design.py data), 120 for
# training, the val scenes (240-259) for validation. Compare with its no-events twin.
base: [_protocol.yaml]
name: design-eventdc-tiny-ambiguous
out_dir: runs/design/eventdc-tiny-ambiguous
data: {root: data/cpu-bench/fullsyn-cpu-ambiguous}
model: {name: eventdc-tiny, overrides: {motion_fill: 5}}
