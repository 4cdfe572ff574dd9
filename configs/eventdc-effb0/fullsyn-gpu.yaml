# EventDC with EfficientNet-B0 encoders (no pretrained weights) on fullsyn: the paper's GPU setting (2 GPUs x batch 2).
# 21000 training samples / global batch 4 = 5250 steps per epoch; 30 epochs = 157500 steps.
# torchrun --nproc_per_node 2 -m eventdc train --config configs/eventdc-effb0/fullsyn-gpu.yaml
base: [../_base/paper-gpu.yaml, ../_data/fullsyn.yaml]
name: eventdc-effb0-fullsyn-gpu
out_dir: runs/eventdc-effb0/fullsyn-gpu
model: {name: eventdc-effb0}
data: {crop: null}   # full 512x256 frames
train: {steps: 157500}
