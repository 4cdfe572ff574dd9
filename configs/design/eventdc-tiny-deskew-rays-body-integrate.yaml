# Design round 11: rounds 9 and 10 together (residual_blocks: 1, integration_steps: 10). Round 9's deeper head
# was better where the LiDAR sees and on the static image and worse on moving objects; round 10's depth
# integration the other way round.
base: [eventdc-tiny-deskew-rays.yaml]
name: design-eventdc-tiny-deskew-rays-body-integrate
out_dir: runs/design/eventdc-tiny-deskew-rays-body-integrate
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, residual_blocks: 1, integration_steps: 10}}
