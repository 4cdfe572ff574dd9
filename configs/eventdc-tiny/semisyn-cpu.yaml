# eventdc-tiny, the real-time CPU variant on semisyn: CPU setting for a 2-core machine.
# eventdc train --config configs/eventdc-tiny/semisyn-cpu.yaml
base: [../_base/cpu.yaml, ../_data/semisyn.yaml]
name: eventdc-tiny-semisyn-cpu
out_dir: runs/eventdc-tiny/semisyn-cpu
model: {name: eventdc-tiny}
# eventdc-tiny's deskew reads each LiDAR point's capture instant (point_times, from calib.yaml's
# lidar_sweep); without a sweep it leaves the points where measured.
data: {crop: [128, 256], options: {point_times: true}}   # random 256x128 crops of the 1216x256 frames
