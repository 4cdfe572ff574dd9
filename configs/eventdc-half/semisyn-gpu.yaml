# EventDC with half the channels on semisyn: the paper's GPU setting (2 GPUs x batch 2).
# 7094 training samples / global batch 4 = 1773 steps per epoch; 30 epochs = 53190 steps.
# torchrun --nproc_per_node 2 -m eventdc train --config configs/eventdc-half/semisyn-gpu.yaml
base: [../_base/paper-gpu.yaml, ../_data/semisyn.yaml]
name: eventdc-half-semisyn-gpu
out_dir: runs/eventdc-half/semisyn-gpu
model: {name: eventdc-half}
data: {crop: null}   # full 1216x256 frames
train: {steps: 53190}
