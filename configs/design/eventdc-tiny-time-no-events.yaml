# eventdc-tiny-time without events: what the events add once the network knows each point's instant.
base: [_protocol.yaml]
name: design-eventdc-tiny-time-no-events
out_dir: runs/design/eventdc-tiny-time-no-events
model: {name: eventdc-tiny, overrides: {motion_fill: 0, point_time: true, use_events: false}}
