# Design round 13's candidate at the shipped budget (4000 steps): the confirmation its rule asks for before
# any test set is scored. Same data, crops and schedule shape.
base: [eventdc-tiny-deskew-rays-integrate4.yaml]
name: design-eventdc-tiny-deskew-rays-integrate4-4k
out_dir: runs/design/eventdc-tiny-deskew-rays-integrate4-4k
train: {steps: 4000}
