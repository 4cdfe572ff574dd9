# Round 25's reference: round 17's preset trained again, same config and seeds, on round 25's machine (a 2-core
# AMD EPYC) and code (the deform conv's product as a convolution since 2026-12-24 evening). Float rounding differs
# from round 17's runs, and a 2000-step training turns that into another draw of its noise (round 6's rerun).
base: [eventdc-tiny-deskew-rays-event-time.yaml]
name: design-eventdc-tiny-deskew-rays-event-time-rerun
out_dir: runs/design/eventdc-tiny-deskew-rays-event-time-rerun
