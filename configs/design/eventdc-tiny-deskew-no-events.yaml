# Design round 5: eventdc-tiny-deskew without events (same data and budget): the velocity from the
# image and the LiDAR alone.
base: [_protocol.yaml]
name: design-eventdc-tiny-deskew-no-events
out_dir: runs/design/eventdc-tiny-deskew-no-events
data: {options: {point_times: true, lidar_motion: true}}
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, use_events: false}}
loss: {w_deskew: 0.1}
