# The embodied feeding run looking through a camera: the fake camera (a pinhole camera rendering
# the plate from 0.35 m above it), the classical segmenter, and the example skill estimator (an
# example so the path runs without a trained model, not the paper's model; docs/perception.md).
# For the fake robot's camera over rosbridge use camera: {name: ros2, options: {preset: realsense}}.
domain:
  name: feeding
  options:
    model: embodied
    plate: thanksgiving
policy:
  name: empc
responder:
  name: simulated_user
  options:
    choice_error: 0.1
    point_noise_px: 4.0
    angle_noise_rad: 0.1
    response_time_s: 6.0
    response_time_sigma: 0.4
perception:
  camera: {name: fake}
  segmenter: {name: classical}
  skill_estimator: {name: example, options: {across: [skewer, twirl]}}
  passes: 16
  max_frame_age_s: 1.0
user:
  g_des: 0.5
  tau_w: 0.5
  impacts: {draw_points: 1.0, shape_mcq: 0.5}
seed: 1
