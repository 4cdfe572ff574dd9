# eventdc-tiny whose distrusted LiDAR point falls back to the closest point of its 5x5 window (IP-Basic's
# rule) instead of to itself, so that the dense loss alone teaches the trust to drop a far misaligned return.
base: [_protocol.yaml]
name: design-eventdc-tiny-fallback
out_dir: runs/design/eventdc-tiny-fallback
model: {name: eventdc-tiny, overrides: {motion_fill: 0, point_fallback: 5}}
