# eventdc-tiny, the real-time CPU variant on semisyn: the paper's GPU setting (2 GPUs x batch 2).
# 7094 training samples / global batch 4 = 1773 steps per epoch; 30 epochs = 53190 steps.
# torchrun --nproc_per_node 2 -m eventdc train --config configs/eventdc-tiny/semisyn-gpu.yaml
base: [../_base/paper-gpu.yaml, ../_data/semisyn.yaml]
name: eventdc-tiny-semisyn-gpu
out_dir: runs/eventdc-tiny/semisyn-gpu
model: {name: eventdc-tiny}
# eventdc-tiny's deskew reads each LiDAR point's capture instant (point_times, from calib.yaml's
# lidar_sweep); without a sweep it leaves the points where measured.
data: {crop: null, options: {point_times: true}}   # full 1216x256 frames
train: {steps: 53190}
