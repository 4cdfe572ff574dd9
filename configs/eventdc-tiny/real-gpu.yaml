# eventdc-tiny, the real-time CPU variant on real: the paper's GPU setting (2 GPUs x batch 2).
# 14845 training samples / global batch 4 = 3711 steps per epoch; 30 epochs = 111330 steps.
# torchrun --nproc_per_node 2 -m eventdc train --config configs/eventdc-tiny/real-gpu.yaml
base: [../_base/paper-gpu.yaml, ../_data/real.yaml]
name: eventdc-tiny-real-gpu
out_dir: runs/eventdc-tiny/real-gpu
model: {name: eventdc-tiny}
# eventdc-tiny's deskew reads each LiDAR point's capture instant (point_times, from calib.yaml's
# lidar_sweep); without a sweep it leaves the points where measured.
data: {crop: null, options: {point_times: true}}   # full 320x256 frames
train: {steps: 111330}
