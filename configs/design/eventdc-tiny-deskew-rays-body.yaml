# Design round 9: round 5's preset with one basic block of the residual head's width at H/2 after its first
# conv (residual_blocks: 1). Round 6's diagnosis put eventdc-tiny's gap to OGNI-DC on lidar_fov in the static
# pixels farther than 3 px from any LiDAR point; a look at them (BENCHMARKS.md, "Design rounds 6 to 11") puts
# nearly all their squared error on the depth edges of the top rows of the LiDAR's view, where tiny is off by
# more than 10 m on more pixels than OGNI-DC, whose full-resolution path is deeper (its stem and first stage).
base: [eventdc-tiny-deskew-rays.yaml]
name: design-eventdc-tiny-deskew-rays-body
out_dir: runs/design/eventdc-tiny-deskew-rays-body
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, residual_blocks: 1}}
