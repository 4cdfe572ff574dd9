# eventdc-tiny whose residual head predicts where the moving objects are (L_moving against the motion masks)
# and, as its last step, blends by that probability the closest point of each pixel's 5x5 window into the
# depth; without events (moving objects from the image and the LiDAR alone).
base: [_protocol.yaml]
name: design-eventdc-tiny-motion-last-no-events
out_dir: runs/design/eventdc-tiny-motion-last-no-events
model: {name: eventdc-tiny, overrides: {motion_fill: 5, use_events: false}}
