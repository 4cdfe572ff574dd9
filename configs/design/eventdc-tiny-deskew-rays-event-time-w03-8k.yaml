# Design round 27: round 17's preset (the shipped eventdc-tiny) with L_deskew weighted 0.3 instead of 1, at the
# shipped pair's 8000 steps. The loss weight is the one lever with a repeated dose-response between lidar_fov and
# the moving objects on val3 (0.3: rounds 6 and 26; 3: round 14); the issue's lidar_fov target is the one missed,
# the moving-object targets have 4-5 points of headroom. It costs nothing at inference.
base: [eventdc-tiny-deskew-rays-event-time.yaml]
name: design-eventdc-tiny-deskew-rays-event-time-w03-8k
out_dir: runs/design/eventdc-tiny-deskew-rays-event-time-w03-8k
train: {steps: 8000}
loss: {w_deskew: 0.3}
