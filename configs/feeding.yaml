# One feeding run with a simulated user, on the embodied model: a Thanksgiving plate in front
# of a Kinova Gen3, the skill-parameter estimator's confidence, IK-planned motions. Every key not
# given here takes its default from empc_core/defaults/run.yaml (the core) and
# empc_feeding/defaults.yaml and plates.yaml (the domain).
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
    choice_error: 0.1        # P(a wrong answer to the shape question)
    point_noise_px: 4.0      # std of a drawn point [px] (2.5 mm on the 1600 px/m crop)
    angle_noise_rad: 0.1     # std of a drawn angle [rad]
    response_time_s: 6.0     # mean time to answer [s] (log-normal)
    response_time_sigma: 0.4
user:
  g_des: 0.5
  tau_w: 0.5
  impacts: {draw_points: 1.0, shape_mcq: 0.5}
  g_des_schedule:
    - {step: 6, g_des: 0.3}
seed: 1
