# Design round 16: round 5's preset with an event correlation feature in the head's guidance
# (event_correlation: 4 cells at H/2, +-8 px). The deskew probe found the learned velocity biased low on
# moving objects (slope 0.40 where events lie within 3 px of the point, 0.10 where none do): the head's
# convolutions add the voxel grid's bins, and matching an edge's early position with its late one needs
# their product (models/event_motion.py). Its no-events twin is the preset's (no events, no correlation).
base: [eventdc-tiny-deskew-rays.yaml]
name: design-eventdc-tiny-deskew-rays-corr
out_dir: runs/design/eventdc-tiny-deskew-rays-corr
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, event_correlation: 4}}
