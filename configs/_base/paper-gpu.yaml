# The paper's optimisation (PAPER.md "Training"): AdamW, OneCycle with 10 % warm-up from 2e-5 to
# 1e-3 and cosine decay to 2e-4; batch 2 per GPU on 2 GPUs, i.e. a global batch of 4.
# Launch: torchrun --nproc_per_node 2 -m eventdc train --config THIS_FILE
# Not stated by the paper (defaults of this project): weight decay, gradient clipping, the number
# of epochs (30), AMP (off), EMA (off).
device: auto
seed: 0
loss: {w_re: 1.0, w_str: 1.0, w_mot: 0.1}
optim: {lr: 1.0e-3, weight_decay: 0.01, betas: [0.9, 0.999], eps: 1.0e-8, grad_clip: 1.0}
schedule: {warmup_fraction: 0.1, initial_lr: 2.0e-5, final_lr: 2.0e-4}
data: {num_workers: 6, hflip: true, color_jitter: 0.2}
train:
  batch_size: 4        # global: 2 per GPU on 2 GPUs; on N GPUs each takes 4/N
  amp: false
  ema_decay: 0.0
  sync_bn: true
  log_every: 50
  ckpt_every: 1000
  val_every: 5000
  image_every: 5000
val: {max_samples: 0, batch_size: 1, metric: rmse_mm}
