# The CPU benchmark protocol (docs/benchmark.md): every method gets this budget on a 2-core machine.
# Data: python benchmarks/cpu_bench.py data   (fullsyn-cpu, seed 0: 4000 train / 100 val / 400 test)
base: [../_base/cpu.yaml, ../_data/fullsyn-cpu.yaml]
data:
  root: data/cpu-bench/fullsyn-cpu
  crop: [128, 128]     # random crops of the 256x128 frames; evaluation is on full frames
threads: 1             # two runs side by side, one core each (benchmarks/cpu_bench.py train --jobs 2)
train:
  steps: 800
  batch_size: 4
  ckpt_every: 100
  val_every: 200
  image_every: 800
val: {max_samples: 100, batch_size: 4, metric: rmse_mm}
