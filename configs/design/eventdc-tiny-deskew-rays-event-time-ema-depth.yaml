# Design round 20 (for the eager latency target): round 17's preset (today's eventdc-tiny) with EMA aligning the
# depth feature only (ema_align_rgb=False): one DCN per encoder stage instead of two. Why: round 19 showed that
# EMA at the finest stages carries lidar_fov (without it there: +2.4 %), and the LiDAR is what is misaligned on
# moving objects, while the image is at the frame time.
base: [eventdc-tiny-deskew-rays-event-time.yaml]
name: design-eventdc-tiny-deskew-rays-event-time-ema-depth
out_dir: runs/design/eventdc-tiny-deskew-rays-event-time-ema-depth
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, guide_event_time: true, ema_align_rgb: false}}
