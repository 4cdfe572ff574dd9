# Design round 10: round 5's preset with OGNI-DC's depth integration in the residual head (integration_steps:
# 10): after the propagation, 10 conjugate-gradient steps towards the depth whose gradients the head predicts,
# pulled towards the propagated depth by a learned per-pixel weight. Rounds 6 to 9 put eventdc-tiny's gap to
# OGNI-DC on lidar_fov on the depth edges of the top rows of the LiDAR's view, farther than 3 px from any
# point; OGNI-DC, which leads there, predicts depth gradients and integrates them instead of correcting a fill.
base: [eventdc-tiny-deskew-rays.yaml]
name: design-eventdc-tiny-deskew-rays-integrate
out_dir: runs/design/eventdc-tiny-deskew-rays-integrate
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, integration_steps: 10}}
