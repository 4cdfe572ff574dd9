# Design round 25: round 17's preset (today's eventdc-tiny, full EMA) with round 13's 4 depth-integration steps.
# Round 13 gained lidar_fov 2.6 % on val3 on round 5's preset, where its events did not pay on moving objects;
# round 21 had it together with round 19's cheaper EMA, which gave lidar_fov back. This is the pair never trained:
# the preset's event cues with the integration. Its cost is tiny_head_cost.py's row "with 4 integration steps".
base: [eventdc-tiny-deskew-rays-event-time.yaml]
name: design-eventdc-tiny-deskew-rays-event-time-integrate4
out_dir: runs/design/eventdc-tiny-deskew-rays-event-time-integrate4
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, guide_event_time: true,
                                        integration_steps: 4}}
