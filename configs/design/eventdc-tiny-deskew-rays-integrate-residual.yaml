# Design round 12: round 10's depth integration with the gradients predicted as a correction of the
# propagated depth's own (integration_residual: true). Round 10's head predicted absolute gradients, which
# start at 0, so its integration started as a smoothing of every depth edge (weight 3 against 4 neighbour
# differences); it gained 3-4 % on moving objects and lost 1.3 % on lidar_fov, where the error is on the
# depth edges of far objects. Here the integration starts as the identity.
base: [eventdc-tiny-deskew-rays.yaml]
name: design-eventdc-tiny-deskew-rays-integrate-residual
out_dir: runs/design/eventdc-tiny-deskew-rays-integrate-residual
model: {name: eventdc-tiny, overrides: {deskew_max_px: 16, guide_rays: true, integration_steps: 10,
                                        integration_residual: true}}
