# Design round 23: cpu-bench's ognidc-cpu with the weight average of eventdc-tiny-deskew-rays-event-time-wavg.
base: [../cpu-bench/ognidc-cpu.yaml]
name: design-ognidc-cpu-wavg
out_dir: runs/design/ognidc-cpu-wavg
train: {ema_decay: 0.998}
