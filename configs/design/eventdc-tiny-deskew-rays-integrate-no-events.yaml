# Design round 10's candidate without events (same data and budget): whether the depth integration's gain
# on moving objects comes with the events (a diagnosis, not a candidate).
base: [_protocol.yaml]
name: design-eventdc-tiny-deskew-rays-integrate-no-events
out_dir: runs/design/eventdc-tiny-deskew-rays-integrate-no-events
data: {options: {point_times: true, lidar_motion: true}}
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, integration_steps: 10, use_events: false}}
loss: {w_deskew: 1.0}
