# Design round 5: eventdc-tiny-deskew's velocity did not learn (val end-point error at the zero
# predictor's on moving objects). Three changes: the guidance sees each pixel's viewing ray (where the
# ego's flow points, which a crop hides), L_deskew balances moving-object and other points (13 % /
# 87 %), and weighs 1 instead of 0.1.
base: [_protocol.yaml]
name: design-eventdc-tiny-deskew-rays
out_dir: runs/design/eventdc-tiny-deskew-rays
data: {options: {point_times: true, lidar_motion: true}}
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true}}
loss: {w_deskew: 1.0}
