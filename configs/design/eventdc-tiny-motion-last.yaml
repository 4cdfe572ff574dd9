# eventdc-tiny whose residual head predicts where the moving objects are (L_moving against the motion masks)
# and, as its last step, blends by that probability the closest point of each pixel's 5x5 window into the
# depth.
base: [_protocol.yaml]
name: design-eventdc-tiny-motion-last
out_dir: runs/design/eventdc-tiny-motion-last
model: {name: eventdc-tiny, overrides: {motion_fill: 5}}
