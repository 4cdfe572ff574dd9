# cpu-bench v2 protocol (docs/benchmark.md): every method gets this budget on a 2-core machine.
# Data: python benchmarks/cpu_bench.py data   (fullsyn-cpu, engine v2, seed 0)
base: [../_base/cpu.yaml, ../_data/fullsyn-cpu.yaml]
data:
  root: data/cpu-bench/fullsyn-cpu
  crop: [128, 128]     # random crops of the 256x128 frames; evaluation is on full frames
threads: 1             # two runs side by side, one core each (benchmarks/cpu_bench.py train --jobs 2)
dcn_backend: numba     # the fastest exact CPU kernel (0.6-0.7x the step time); no effect on baselines
# Errors in units of 10 m (the networks' depth scale) and no supervision beyond KITTI's 80 m cap, so
# that the far field does not drown the loss; a clip that binds on few steps (docs/training.md).
# w_moving trains EventDC's moving-object probability (its motion fill) against the data's motion masks;
# a model without that output (every baseline, the paper's head) has no such term.
loss: {w_re: 1.0, w_str: 1.0, w_mot: 0.1, unit_m: 10.0, max_depth_m: 80.0, w_moving: 1.0}
optim: {grad_clip: 30.0}
train:
  steps: 2000
  batch_size: 4
  ckpt_every: 250
  val_every: 500
  image_every: 2000
val: {max_samples: 0, batch_size: 4, metric: rmse_mm, region: lidar_fov, max_depth: 80.0}
