# Design round 13's no-events twin at the shipped budget (4000 steps), for the confirmation.
base: [eventdc-tiny-deskew-rays-integrate4-no-events.yaml]
name: design-eventdc-tiny-deskew-rays-integrate4-no-events-4k
out_dir: runs/design/eventdc-tiny-deskew-rays-integrate4-no-events-4k
train: {steps: 4000}
