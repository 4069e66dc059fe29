# One hair-grooming run with a simulated user: a head model in front of a Kinova Gen3, a tangle
# detector and stroke planner for the confidence, IK-planned strokes along the head's surface.
# Every key not given here takes its default from empc_core/defaults/run.yaml (the core) and
# empc_hair_grooming/defaults.yaml (the domain).
domain:
  name: hair_grooming
policy:
  name: empc
responder:
  name: simulated_user
  options:
    choice_error: 0.1        # P(a wrong answer to a multiple-choice question)
    point_noise_px: 3.0      # std of a drawn point [px] (3.75 mm at 800 px/m)
    response_time_s: 6.0     # mean time to answer [s] (log-normal)
    response_time_sigma: 0.4
user:
  g_des: 0.5
  tau_w: 0.5
  impacts: {draw_stroke: 1.0, choose_section: 0.5, style_mcq: 0.5}
seed: 1
