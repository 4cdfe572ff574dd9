# eventdc-tiny-gate without events: how much of the detector's skill the events give.
base: [_protocol.yaml]
name: design-eventdc-tiny-gate-no-events
out_dir: runs/design/eventdc-tiny-gate-no-events
model: {name: eventdc-tiny, overrides: {motion_fill: 0, misalignment_gate: 0.3, use_events: false}}
loss: {w_re: 1.0, w_str: 1.0, w_mot: 0.1, unit_m: 10.0, max_depth_m: 80.0, w_mis: 1.0}
