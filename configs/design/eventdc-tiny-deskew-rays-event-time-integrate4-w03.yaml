# Design round 26: round 25's candidate (round 17's preset with 4 depth-integration steps) with L_deskew weighted
# 0.3 instead of 1. The deskew's loss weight has been a dose-response between the regions on val3: 0.3 (round 6)
# bought lidar_fov 3.1 % for +1.6 % on lidar_fov_dynamic, 3 (round 14) the other way round (+3.4 % / -3.2 %).
# Round 25's integration bought both moving regions (-3.6 % / -2.6 %) and left lidar_fov level (+0.6 %): this is
# the two together, a lidar_fov lever with the moving-object cost paid for. Its cost is round 25's (the loss
# weight costs nothing at inference).
base: [eventdc-tiny-deskew-rays-event-time-integrate4.yaml]
name: design-eventdc-tiny-deskew-rays-event-time-integrate4-w03
out_dir: runs/design/eventdc-tiny-deskew-rays-event-time-integrate4-w03
loss: {w_deskew: 0.3}
