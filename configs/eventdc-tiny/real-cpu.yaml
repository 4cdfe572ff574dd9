# eventdc-tiny, the real-time CPU variant on real: CPU setting for a 2-core machine.
# eventdc train --config configs/eventdc-tiny/real-cpu.yaml
base: [../_base/cpu.yaml, ../_data/real.yaml]
name: eventdc-tiny-real-cpu
out_dir: runs/eventdc-tiny/real-cpu
model: {name: eventdc-tiny}
# eventdc-tiny's deskew reads each LiDAR point's capture instant (point_times, from calib.yaml's
# lidar_sweep); without a sweep it leaves the points where measured.
data: {crop: [128, 160], options: {point_times: true}}   # random 160x128 crops of the 320x256 frames
