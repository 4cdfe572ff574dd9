# After design round 6: eventdc-small with eventdc-tiny's frozen additions (rounds 3 and 5: the motion
# fill, the learned deskew and the viewing rays), so that the mid-size preset can take them from a
# validation run, not a test set.
base: [_protocol.yaml]
name: design-eventdc-small-deskew-rays
out_dir: runs/design/eventdc-small-deskew-rays
data: {options: {point_times: true, lidar_motion: true}}
model: {name: eventdc-small, overrides: {motion_fill: 5, deskew_max_px: 16, guide_rays: true}}
loss: {w_deskew: 1.0}
