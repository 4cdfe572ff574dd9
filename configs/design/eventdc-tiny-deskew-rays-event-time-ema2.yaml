# Design round 19 (for the eager latency target): round 17's preset (today's eventdc-tiny) with EMA at the two
# deepest encoder stages only (1/16 and 1/32) and ema=False's plain fusion conv at 1/4 and 1/8 (ema_first_stage).
# Why: EMA takes about a quarter of eventdc-tiny's eager time at 320x256, most of it at the two finest stages.
base: [eventdc-tiny-deskew-rays-event-time.yaml]
name: design-eventdc-tiny-deskew-rays-event-time-ema2
out_dir: runs/design/eventdc-tiny-deskew-rays-event-time-ema2
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, guide_event_time: true, ema_first_stage: 2}}
