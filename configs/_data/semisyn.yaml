# EventDC-SemiSyn (1216x256; `eventdc build semisyn` from KITTI)
data:
  dataset: eventdc
  root: data/semisyn
  train_split: train
  val_split: val
  representation: {name: voxel, num_bins: 5}   # PAPER.md default: 5-bin voxel grid, +-15 ms
