# Design round 5: eventdc-tiny-deskew-rays-no-events at twice the common budget (4000 steps), because
# the event model's deskew loss was still falling at 2000 steps. Same data, crops and schedule shape.
base: [eventdc-tiny-deskew-rays-no-events.yaml]
name: design-eventdc-tiny-deskew-rays-no-events-4k
out_dir: runs/design/eventdc-tiny-deskew-rays-no-events-4k
train: {steps: 4000}
