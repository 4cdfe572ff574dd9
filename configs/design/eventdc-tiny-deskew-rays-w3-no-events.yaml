# Design round 14's candidate without events (same data and budget): its no-events twin, which asks whether
# a velocity trained harder makes the events pay on moving objects.
base: [eventdc-tiny-deskew-rays-no-events.yaml]
name: design-eventdc-tiny-deskew-rays-w3-no-events
out_dir: runs/design/eventdc-tiny-deskew-rays-w3-no-events
loss: {w_deskew: 3.0}
