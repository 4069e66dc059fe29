# One feeding run with a simulated user. Every key not given here takes its default from
# empc_core/defaults/run.yaml (the core) and empc_feeding/defaults.yaml (the domain).
domain:
  name: feeding
  options:
    p_success: 0.8
policy:
  name: empc
responder:
  name: simulated_user
  options:
    choice_error: 0.1
user:
  g_des: 0.5
  tau_w: 0.5
  impacts: {draw_points: 1.0, shape_mcq: 0.5}
  g_des_schedule:
    - {step: 6, g_des: 0.3}
seed: 1
