# Design round 5: eventdc-tiny-deskew-rays without events (same data and budget).
base: [_protocol.yaml]
name: design-eventdc-tiny-deskew-rays-no-events
out_dir: runs/design/eventdc-tiny-deskew-rays-no-events
data: {options: {point_times: true, lidar_motion: true}}
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, use_events: false}}
loss: {w_deskew: 1.0}
