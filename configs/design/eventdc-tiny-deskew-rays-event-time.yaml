# Design round 17: round 5's preset with each pixel's mean event time and event magnitude in the head's guidance
# (guide_event_time). The deskew probe on val3: of the exact displacement's gain on lidar_fov_dynamic (3619 ->
# 3130 mm), most comes from the points it moves by under 2 px (3310 mm with the exact one on those alone, 3598
# on the 4-8 px ones), where the learned displacement is about 0.4 of the exact one: the velocity that matters
# is a slow edge's, which crosses a few pixels in the window. Its no-events twin is the preset's.
base: [eventdc-tiny-deskew-rays.yaml]
name: design-eventdc-tiny-deskew-rays-event-time
out_dir: runs/design/eventdc-tiny-deskew-rays-event-time
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, guide_event_time: true}}
