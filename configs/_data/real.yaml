# EventDC-Real (320x256; recorded, or `eventdc build rosbag`, or the real-like synth preset)
data:
  dataset: eventdc
  root: data/eventdc-real
  train_split: train
  val_split: val
  representation: {name: voxel, num_bins: 5}   # PAPER.md default: 5-bin voxel grid, +-15 ms
