# EventDC with EfficientNet-B0 encoders (no pretrained weights) on real: the paper's GPU setting (2 GPUs x batch 2).
# 14845 training samples / global batch 4 = 3711 steps per epoch; 30 epochs = 111330 steps.
# torchrun --nproc_per_node 2 -m eventdc train --config configs/eventdc-effb0/real-gpu.yaml
base: [../_base/paper-gpu.yaml, ../_data/real.yaml]
name: eventdc-effb0-real-gpu
out_dir: runs/eventdc-effb0/real-gpu
model: {name: eventdc-effb0}
data: {crop: null}   # full 320x256 frames
train: {steps: 111330}
