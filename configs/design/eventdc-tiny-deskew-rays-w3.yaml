# Design round 14: round 5's preset with L_deskew weighted 3 instead of 1. On val3 the engine's exact
# displacement fed to round 13's 4000-step model is worth -17 % on lidar_fov_dynamic, its learned one -5 %
# (its twin's -3 %): the learned velocity moves a moving object's points by 0.41 of their true displacement
# (least squares; the twin's by 0.08), and round 5's training L_deskew was still falling at the end.
base: [eventdc-tiny-deskew-rays.yaml]
name: design-eventdc-tiny-deskew-rays-w3
out_dir: runs/design/eventdc-tiny-deskew-rays-w3
loss: {w_deskew: 3.0}
