# Design round 17's confirmation: eventdc-tiny-deskew-rays-event-time at twice the common budget (4000 steps),
# as round 5's preset was shipped. Its twin: eventdc-tiny-deskew-rays-no-events-4k (the preset's, trained again).
base: [eventdc-tiny-deskew-rays-event-time.yaml]
name: design-eventdc-tiny-deskew-rays-event-time-4k
out_dir: runs/design/eventdc-tiny-deskew-rays-event-time-4k
train: {steps: 4000}
