# Design round 18: round 17's preset (today's eventdc-tiny) with the deskew's velocity blended with a
# confidence-weighted mean over each pixel's 15x15 window (velocity_pooling). Why: round 16's probe put the
# learned displacement's slope on moving points at 0.40 with events within 3 px and 0.10 without; a point
# inside an object, away from its edges' events, could take the velocity its edges show. Its no-events twin
# is the preset's (without events the pooled velocity is learned all the same, so the twin is this config
# with use_events: false; run only if the round passes).
base: [eventdc-tiny-deskew-rays-event-time.yaml]
name: design-eventdc-tiny-deskew-rays-event-time-pool
out_dir: runs/design/eventdc-tiny-deskew-rays-event-time-pool
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, guide_event_time: true, velocity_pooling: 15}}
