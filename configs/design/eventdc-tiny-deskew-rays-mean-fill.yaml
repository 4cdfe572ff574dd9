# Design round 6: round 5's preset with the mean fill under the correction (the mean inverse depth of a
# cell's points instead of its closest point). The closest fill fattens every foreground object over the
# background beside it, which the correction must undo where the LiDAR sees; the motion fill keeps the
# closest point on moving objects either way.
base: [eventdc-tiny-deskew-rays.yaml]
name: design-eventdc-tiny-deskew-rays-mean-fill
out_dir: runs/design/eventdc-tiny-deskew-rays-mean-fill
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, fill: mean}}
