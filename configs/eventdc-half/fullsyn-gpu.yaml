# EventDC with half the channels on fullsyn: the paper's GPU setting (2 GPUs x batch 2).
# 21000 training samples / global batch 4 = 5250 steps per epoch; 30 epochs = 157500 steps.
# torchrun --nproc_per_node 2 -m eventdc train --config configs/eventdc-half/fullsyn-gpu.yaml
base: [../_base/paper-gpu.yaml, ../_data/fullsyn.yaml]
name: eventdc-half-fullsyn-gpu
out_dir: runs/eventdc-half/fullsyn-gpu
model: {name: eventdc-half}
data: {crop: null}   # full 512x256 frames
train: {steps: 157500}
