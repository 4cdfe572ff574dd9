# Design round 21: round 17's preset (today's eventdc-tiny) with round 19's EMA at the two deepest stages only
# and round 13's 4 depth-integration steps together. Round 19's change saves about 16 % of the eager time and
# costs lidar_fov 2.4 % on val3; round 13's integration gained lidar_fov 2.6 % and costs the latency; together
# they might keep both.
base: [eventdc-tiny-deskew-rays-event-time.yaml]
name: design-eventdc-tiny-deskew-rays-event-time-ema2-integrate4
out_dir: runs/design/eventdc-tiny-deskew-rays-event-time-ema2-integrate4
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, guide_event_time: true, ema_first_stage: 2,
                                        integration_steps: 4}}
