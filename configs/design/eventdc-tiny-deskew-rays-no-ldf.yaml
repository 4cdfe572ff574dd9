# Design round 6: round 5's preset (eventdc-tiny-deskew-rays) without LDF. cpu-bench's no-LDF ablation
# was better on moving objects and worse where the LiDAR sees; a design change is decided on val.
base: [eventdc-tiny-deskew-rays.yaml]
name: design-eventdc-tiny-deskew-rays-no-ldf
out_dir: runs/design/eventdc-tiny-deskew-rays-no-ldf
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, ldf: false}}
