# eventdc-tiny with the misalignment gate: a per-point probability of being misaligned, trained by L_mis
# against the GT, drops the points above 0.3 before the fill, the blend and the propagation anchors.
base: [_protocol.yaml]
name: design-eventdc-tiny-gate
out_dir: runs/design/eventdc-tiny-gate
model: {name: eventdc-tiny, overrides: {motion_fill: 0, misalignment_gate: 0.3}}
loss: {w_re: 1.0, w_str: 1.0, w_mot: 0.1, unit_m: 10.0, max_depth_m: 80.0, w_mis: 1.0}
