# Design round 21's candidate without events (its twin): round 5's twin with EMA at the two deepest stages only
# and 4 depth-integration steps, for the candidate's events' share on val3.
base: [eventdc-tiny-deskew-rays-no-events.yaml]
name: design-eventdc-tiny-deskew-rays-ema2-integrate4-no-events
out_dir: runs/design/eventdc-tiny-deskew-rays-ema2-integrate4-no-events
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, use_events: false, ema_first_stage: 2,
                                        integration_steps: 4}}
