# Design round 13: round 10's depth integration with 4 conjugate-gradient steps instead of 10. Round 10
# passed the rule against the preset's rerun on both design splits, but its 10 steps cost 3-14 ms in ONNX
# Runtime and 12-26 ms eager at 320x256, past eventdc-tiny's latency target; this asks how much of its
# gain 4 steps keep.
base: [eventdc-tiny-deskew-rays.yaml]
name: design-eventdc-tiny-deskew-rays-integrate4
out_dir: runs/design/eventdc-tiny-deskew-rays-integrate4
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, integration_steps: 4}}
