# Design round 7: round 5's preset with its 12 propagation steps reading neighbours 1, 2 and 4 px away in
# turn (reach 28 px instead of 12, same weights and cost). Round 6 found eventdc-tiny behind OGNI-DC on the
# static lidar_fov pixels farther than 3 px from any LiDAR point, the ones the head has to reach across.
base: [eventdc-tiny-deskew-rays.yaml]
name: design-eventdc-tiny-deskew-rays-reach
out_dir: runs/design/eventdc-tiny-deskew-rays-reach
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, propagation_dilations: [1, 2, 4]}}
