# EventDC-FullSyn equivalent (512x256; `eventdc synth --preset fullsyn`)
data:
  dataset: eventdc
  root: data/fullsyn
  train_split: train
  val_split: val
  representation: {name: voxel, num_bins: 5}   # PAPER.md default: 5-bin voxel grid, +-15 ms
