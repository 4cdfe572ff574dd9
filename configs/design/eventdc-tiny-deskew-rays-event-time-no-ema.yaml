# Design round 19 (for the eager latency target): round 17's preset (today's eventdc-tiny) without EMA (a plain
# fusion conv per encoder stage), the cheapest form; candidate A keeps EMA at the two deepest stages.
base: [eventdc-tiny-deskew-rays-event-time.yaml]
name: design-eventdc-tiny-deskew-rays-event-time-no-ema
out_dir: runs/design/eventdc-tiny-deskew-rays-event-time-no-ema
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, guide_event_time: true, ema: false}}
