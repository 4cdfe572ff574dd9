# Design round 8: round 5's preset whose guidance also sees how far the fill reached for each pixel
# (guide_fill_level). Round 6 found eventdc-tiny behind OGNI-DC on the static lidar_fov pixels farther than
# 3 px from any LiDAR point, and round 7's longer propagation reach did not help: tell the head where it
# extrapolates instead. Same cost (the guide's input is zero-padded to 16 channels either way).
base: [eventdc-tiny-deskew-rays.yaml]
name: design-eventdc-tiny-deskew-rays-fill-level
out_dir: runs/design/eventdc-tiny-deskew-rays-fill-level
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, guide_fill_level: true}}
