# eventdc-tiny that also reads each LiDAR point's capture instant (point_time: the sweep puts the image's
# left columns ~20 ms before it and the right ones at it), so that it can tell how far a point has drifted.
base: [_protocol.yaml]
name: design-eventdc-tiny-time
out_dir: runs/design/eventdc-tiny-time
model: {name: eventdc-tiny, overrides: {motion_fill: 0, point_time: true}}
