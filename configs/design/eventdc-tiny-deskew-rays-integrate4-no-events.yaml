# Design round 13's candidate without events (same data and budget): its no-events twin.
base: [_protocol.yaml]
name: design-eventdc-tiny-deskew-rays-integrate4-no-events
out_dir: runs/design/eventdc-tiny-deskew-rays-integrate4-no-events
data: {options: {point_times: true, lidar_motion: true}}
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, integration_steps: 4, use_events: false}}
loss: {w_deskew: 1.0}
