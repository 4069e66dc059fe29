# The feeding run of configs/feeding.yaml with three transparent interactions beside the paper's
# shape question and drawing (issue 22; empc_feeding/interactions.py): "Which one next?" (the
# person chooses the next item: it reorders the plan), "A smaller or a bigger bite?" (a parameter
# of the coming bite) and an explanation ("I'll pick up the turkey next"; nothing to answer).
# Their q_d, q_rd and K(q) are assumptions, with the range over which the conclusions hold, in
# docs/model.md ("Transparent interactions"). configs/feeding.yaml and the paper's study keep
# the paper's query set: a query type added there would change every E-MPC decision.
domain:
  name: feeding
  options:
    model: embodied
    plate: thanksgiving
    queries:
      which_next:            # a real choice of the person's own meal
        q_d: 1
        q_rd: 1
        impact: 0.6
        form: choice
        effect: plan
      bite_size:             # two words to choose from, about the coming bite
        q_d: 0.5
        q_rd: 0.5
        impact: 0.4
        form: choice
        effect: parameter
      explain_next:          # said, not asked
        q_d: 0.2
        q_rd: 0.2
        impact: 0.2
        form: explanation
        effect: none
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
user:
  g_des: 0.5
  tau_w: 0.5
  impacts: {draw_points: 1.0, shape_mcq: 0.5}
  g_des_schedule:
    - {step: 6, g_des: 0.3}
seed: 1
