# EventDC at paper size (43.2 M in the paper) on real: the paper's GPU setting (2 GPUs x batch 2).
# 14845 training samples / global batch 4 = 3711 steps per epoch; 30 epochs = 111330 steps.
# torchrun --nproc_per_node 2 -m eventdc train --config configs/eventdc/real-gpu.yaml
base: [../_base/paper-gpu.yaml, ../_data/real.yaml]
name: eventdc-real-gpu
out_dir: runs/eventdc/real-gpu
model: {name: eventdc}
data: {crop: null}   # full 320x256 frames
train: {steps: 111330}
