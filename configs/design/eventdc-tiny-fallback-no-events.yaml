# eventdc-tiny-fallback without events.
base: [_protocol.yaml]
name: design-eventdc-tiny-fallback-no-events
out_dir: runs/design/eventdc-tiny-fallback-no-events
model: {name: eventdc-tiny, overrides: {point_fallback: 5, use_events: false}}
