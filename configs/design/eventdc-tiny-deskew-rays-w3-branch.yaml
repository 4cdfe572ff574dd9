# Design round 15: round 14 (L_deskew weighted 3) with the velocity predicted by layers of its own
# (velocity_branch). Round 14 bought 1-3 % on moving objects with 3.4 % on lidar_fov and 9 % on static (val3):
# in the head the velocity is two channels of the output layer that also gives the depth, from the same
# 24-channel features, so weighting it more takes those features from the depth.
base: [eventdc-tiny-deskew-rays-w3.yaml]
name: design-eventdc-tiny-deskew-rays-w3-branch
out_dir: runs/design/eventdc-tiny-deskew-rays-w3-branch
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, velocity_branch: true}}
