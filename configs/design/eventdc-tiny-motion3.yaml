# Design round 4: eventdc-tiny whose motion fill takes the closest point of a 3x3 window instead of 5x5
# (with a perfect motion mask, 3x3 is the best single window on the val split: benchmarks/design.py,
# "window oracle").
base: [_protocol.yaml]
name: design-eventdc-tiny-motion3
out_dir: runs/design/eventdc-tiny-motion3
model: {name: eventdc-tiny, overrides: {motion_fill: 3}}
