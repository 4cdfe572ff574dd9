# Design round 4 pilot: eventdc-tiny-ambiguous without events (same data and budget).
base: [_protocol.yaml]
name: design-eventdc-tiny-ambiguous-no-events
out_dir: runs/design/eventdc-tiny-ambiguous-no-events
data: {root: data/cpu-bench/fullsyn-cpu-ambiguous}
model: {name: eventdc-tiny, overrides: {motion_fill: 5, use_events: false}}
