# eventdc-tiny, the real-time CPU variant on fullsyn-cpu: CPU setting for a 2-core machine.
# eventdc train --config configs/eventdc-tiny/fullsyn-cpu.yaml
base: [../_base/cpu.yaml, ../_data/fullsyn-cpu.yaml]
name: eventdc-tiny-fullsyn-cpu
out_dir: runs/eventdc-tiny/fullsyn-cpu
model: {name: eventdc-tiny}
# eventdc-tiny's deskew reads each LiDAR point's capture instant (point_times, from calib.yaml's
# lidar_sweep), and L_deskew trains it against the engine's lidar_motion (engine v3 data).
data: {crop: null, options: {point_times: true, lidar_motion: true}}   # full 256x128 frames
loss: {w_deskew: 0.3}   # the shipped preset's weight since design round 27 (docs/model.md, "Deskew")
