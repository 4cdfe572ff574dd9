# Design round 6: round 5's preset with L_deskew weighted 0.3 instead of 1. Round 5's deskew cost the
# image above the LiDAR 6-10 % ('static'), and its loss weight was never varied.
base: [eventdc-tiny-deskew-rays.yaml]
name: design-eventdc-tiny-deskew-rays-w03
out_dir: runs/design/eventdc-tiny-deskew-rays-w03
loss: {w_deskew: 0.3}
