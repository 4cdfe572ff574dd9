# CPU settings sized for a 2-core machine with no GPU: the paper's optimiser and schedule, a small
# global batch and crop, data loading in the main process (both cores go to the model), frequent
# checkpoints so a kill loses little, and validation on a subset.
device: cpu
seed: 0
threads: 0             # torch and numba defaults (one per core); 1 on a busy shared machine
loss: {w_re: 1.0, w_str: 1.0, w_mot: 0.1}
optim: {lr: 1.0e-3, weight_decay: 0.01, betas: [0.9, 0.999], eps: 1.0e-8, grad_clip: 1.0}
schedule: {warmup_fraction: 0.1, initial_lr: 2.0e-5, final_lr: 2.0e-4}
data: {num_workers: 0, hflip: true, color_jitter: 0.2}
train:
  steps: 3000
  batch_size: 2
  amp: false           # bfloat16 autocast on CPU is slower than float32 on most x86 CPUs
  ema_decay: 0.0
  log_every: 10
  ckpt_every: 100
  val_every: 500
  image_every: 500
val: {max_samples: 100, batch_size: 1, metric: rmse_mm}
