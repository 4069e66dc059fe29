# One assembly run with a simulated user: a peg, a bracket and a screw on the table in front of a
# Kinova Gen3, a fixture with their holes, the ensemble pose estimator's confidence, IK-planned
# motions. Every key not given here takes its default from empc_core/defaults/run.yaml (the
# core) and empc_assembly/defaults.yaml (the domain).
domain:
  name: assembly
  options: {}
task:
  steps: 14                  # one round: peg 4 steps, bracket 5, screw 5
policy:
  name: empc
responder:
  name: simulated_user
  options:
    choice_error: 0.05       # P(a wrong yes/no or part choice)
    point_noise_px: 1.5      # std of a marked point [px] (0.75 mm at 2000 px/m)
    response_time_s: 6.0     # mean time to answer [s] (log-normal)
    response_time_sigma: 0.4
user:
  g_des: 0.5
  tau_w: 0.5
  impacts: {mark_alignment: 1.0, confirm_alignment: 0.5, choose_part: 0.5}
seed: 1
