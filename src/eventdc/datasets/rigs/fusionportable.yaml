# FusionPortable(-V2) handheld/vehicle rig, as used for EventDC-Real: FLIR BFS-U3-31S4C colour
# camera, DAVIS346 event camera, Ouster OS1-128 LiDAR. This preset gives the topic names and the
# output geometry only; the calibration (camera, event_camera, extrinsics) must come from the
# rig.yaml that names this preset, taken from the sequence's calibration files. Topic names differ
# between releases: check them with `rosbags-info BAG` (or `rosbag info`) and override here if needed.
topics:
  image: /stereo/frame_left/image_raw/compressed
  events: /stereo/davis_left/events
  lidar: /os_cloud_node/points
lidar:
  beams: 128
  sparse_beam_step: 8      # every 8th beam: 16 of 128 (the paper's "Real" setting)
  ring_field: ring
  time_field: t
output:
  view: event              # the DAVIS346 view; RGB is warped into it
  crop: [320, 256]         # width, height, centred in the 346x260 event image
  event_window_us: [-15000, 15000]
