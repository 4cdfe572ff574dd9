# Design round 23 (a probe of the training protocol): round 17's preset (eventdc-tiny's) with a debiased
# exponential average of the weights (time constant 500 steps, a quarter of the 2000-step budget), which costs
# no latency; ognidc-cpu-wavg is OGNI-DC with the same, so that the gain is judged against the best RGB-D
# baseline's (BENCHMARKS.md, "Design round 23").
base: [eventdc-tiny-deskew-rays-event-time.yaml]
name: design-eventdc-tiny-deskew-rays-event-time-wavg
out_dir: runs/design/eventdc-tiny-deskew-rays-event-time-wavg
train: {ema_decay: 0.998}
