# Round 5's preset's no-events twin (eventdc-tiny-deskew-rays-no-events) trained again, same seeds, on the code
# of rounds 13 to 15 (2026-12-24), as the preset itself was (eventdc-tiny-deskew-rays-rerun): the events' share
# of round 5's preset on val3, beside those of rounds 13 to 15's designs.
base: [eventdc-tiny-deskew-rays-no-events.yaml]
name: design-eventdc-tiny-deskew-rays-no-events-rerun
out_dir: runs/design/eventdc-tiny-deskew-rays-no-events-rerun
