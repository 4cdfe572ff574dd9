# Design round 24 (a probe of the training protocol): round 23's weight average at the shipped pair's budget of
# 8000 steps, its time constant (2000 steps) a quarter of the budget as in round 23 (BENCHMARKS.md, "Design round 24").
base: [eventdc-tiny-deskew-rays-event-time.yaml]
name: design-eventdc-tiny-deskew-rays-event-time-wavg-8k
out_dir: runs/design/eventdc-tiny-deskew-rays-event-time-wavg-8k
train: {steps: 8000, ema_decay: 0.9995}
