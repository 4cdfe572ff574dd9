# Design round 22 (for the eager latency target): round 17's preset (today's eventdc-tiny) with EMA from encoder
# stage 1 on (ema_first_stage=1): the plain fusion conv at 1/4 resolution, EMA's costliest stage. Round 19's EMA
# from stage 2 cost lidar_fov 2.4 % on val3; this asks whether stage 1 alone carries it.
base: [eventdc-tiny-deskew-rays-event-time.yaml]
name: design-eventdc-tiny-deskew-rays-event-time-ema1
out_dir: runs/design/eventdc-tiny-deskew-rays-event-time-ema1
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, guide_event_time: true, ema_first_stage: 1}}
