# Design round 27's no-events twin: round 17's preset's twin (round 5's, eventdc-tiny-deskew-rays-no-events: without
# events guide_event_time builds nothing) with L_deskew weighted 0.3, at 8000 steps, trained only if round 27's
# candidate passes its rule (benchmarks/design.py, deskew_weight_8k_verdict).
base: [eventdc-tiny-deskew-rays-no-events.yaml]
name: design-eventdc-tiny-deskew-rays-no-events-w03-8k
out_dir: runs/design/eventdc-tiny-deskew-rays-no-events-w03-8k
train: {steps: 8000}
loss: {w_deskew: 0.3}
