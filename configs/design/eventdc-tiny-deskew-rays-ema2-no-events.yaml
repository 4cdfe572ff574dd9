# Design round 19's candidate A (eventdc-tiny-deskew-rays-event-time-ema2) without events: its events' share on val3
# against that of round 17's pair (the preset's twin is eventdc-tiny-deskew-rays-no-events-rerun).
base: [eventdc-tiny-deskew-rays-no-events.yaml]
name: design-eventdc-tiny-deskew-rays-ema2-no-events
out_dir: runs/design/eventdc-tiny-deskew-rays-ema2-no-events
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, use_events: false, ema_first_stage: 2}}
