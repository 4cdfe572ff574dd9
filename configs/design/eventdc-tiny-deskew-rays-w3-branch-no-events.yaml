# Design round 15's candidate without events (same data and budget): its no-events twin.
base: [eventdc-tiny-deskew-rays-w3-no-events.yaml]
name: design-eventdc-tiny-deskew-rays-w3-branch-no-events
out_dir: runs/design/eventdc-tiny-deskew-rays-w3-branch-no-events
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, use_events: false, velocity_branch: true}}
