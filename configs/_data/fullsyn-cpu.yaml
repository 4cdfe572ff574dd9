# fullsyn-cpu (256x128; `eventdc synth --preset fullsyn-cpu`), the CPU benchmark data
data:
  dataset: eventdc
  root: data/fullsyn-cpu
  train_split: train
  val_split: val
  representation: {name: voxel, num_bins: 5}   # PAPER.md default: 5-bin voxel grid, +-15 ms
