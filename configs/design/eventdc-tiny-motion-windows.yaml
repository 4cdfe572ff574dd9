# Design round 4: eventdc-tiny whose motion fill blends a per-pixel softmax mixture of the closest points
# of 3x3, 5x5, 9x9 and 15x15 windows, so that the window can follow how far each object moved (with a
# perfect motion mask, the best window per object would cut the val moving-object RMSE by a quarter:
# benchmarks/design.py, "window oracle").
base: [_protocol.yaml]
name: design-eventdc-tiny-motion-windows
out_dir: runs/design/eventdc-tiny-motion-windows
model: {name: eventdc-tiny, overrides: {motion_fill: [3, 5, 9, 15]}}
