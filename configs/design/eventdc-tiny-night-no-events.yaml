# Design round 5 pilot: eventdc-tiny-night without events (same data and budget).
base: [_protocol.yaml]
name: design-eventdc-tiny-night-no-events
out_dir: runs/design/eventdc-tiny-night-no-events
data: {root: data/cpu-bench/fullsyn-cpu-night}
model: {name: eventdc-tiny, overrides: {use_events: false}}
