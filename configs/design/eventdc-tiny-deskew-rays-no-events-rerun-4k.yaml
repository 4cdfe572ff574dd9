# Round 5's no-events twin at 4000 steps (eventdc-tiny-deskew-rays-no-events-4k) trained again on the code of
# 2026-12-24, both seeds: the twin of round 17's confirmation (eventdc-tiny-deskew-rays-event-time-4k); without
# events guide_event_time builds nothing, so it is also that design's no-events twin.
base: [eventdc-tiny-deskew-rays-no-events-4k.yaml]
name: design-eventdc-tiny-deskew-rays-no-events-rerun-4k
out_dir: runs/design/eventdc-tiny-deskew-rays-no-events-rerun-4k
