# Design round 5 control: today's eventdc-tiny with guide_rays only (no deskew), so that the deskew's
# gain in eventdc-tiny-deskew-rays is not the viewing rays' own.
base: [_protocol.yaml]
name: design-eventdc-tiny-rays
out_dir: runs/design/eventdc-tiny-rays
model: {name: eventdc-tiny, overrides: {guide_rays: true}}
