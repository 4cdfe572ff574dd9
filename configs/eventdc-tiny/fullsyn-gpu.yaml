# eventdc-tiny, the real-time CPU variant on fullsyn: the paper's GPU setting (2 GPUs x batch 2).
# 21000 training samples / global batch 4 = 5250 steps per epoch; 30 epochs = 157500 steps.
# torchrun --nproc_per_node 2 -m eventdc train --config configs/eventdc-tiny/fullsyn-gpu.yaml
base: [../_base/paper-gpu.yaml, ../_data/fullsyn.yaml]
name: eventdc-tiny-fullsyn-gpu
out_dir: runs/eventdc-tiny/fullsyn-gpu
model: {name: eventdc-tiny}
# eventdc-tiny's deskew reads each LiDAR point's capture instant (point_times, from calib.yaml's
# lidar_sweep), and L_deskew trains it against the engine's lidar_motion (engine v3 data).
data: {crop: null, options: {point_times: true, lidar_motion: true}}   # full 512x256 frames
train: {steps: 157500}
loss: {w_deskew: 0.3}   # the shipped preset's weight since design round 27 (docs/model.md, "Deskew")
