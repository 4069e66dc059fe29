# Defaults of the hair-grooming domain. A run's domain.options are merged over these.
# Angles of the head model are in degrees (_deg), lengths in metres (_m).
skills:
  detangle_spray: "Spray detangler on a section from a short distance."
  comb: "Comb a section: one stroke from its start to its end point along the hair."
  smooth: "A light smoothing pass along the middle of a section."
queries:
  draw_stroke:               # hard, task-assistive for comb
    q_d: 2
    q_rd: 2
    impact: 1.0
    assists: [comb]
    form: points
  choose_section:            # easy, engagement-only: the plan fixes the order (see docs in domain.py)
    q_d: 1
    q_rd: 1
    impact: 0.5
    assists: []
    form: choice
  style_mcq:                 # easy, engagement-only
    q_d: 1
    q_rd: 1
    impact: 0.5
    assists: []
    form: choice
prompts:
  draw_stroke: "Draw where the comb should start and end"
  choose_section: "Which section should I do next?"
  style_mcq: "Which style do you prefer today?"
styles: [natural, sleek, parted_left, parted_right]   # the first is the simulated person's answer
head:                        # a sphere in base_link, its back towards the arm
  centre_m: [0.45, 0.0, 0.2]
  radius_m: 0.09
  yaw_deg: 0.0               # face direction from the base's +x towards +y
# Sections: patches |theta - theta_deg| <= half_theta_deg, |phi - phi_deg| <= half_phi_deg (head
# frame: theta from the top, phi from the face towards the person's left); growth_deg the
# hair's direction from "down the head" towards +phi. All on the side the arm can reach with the
# comb along the surface normal (the face side and the low nape are beyond it from behind).
sections:
  crown:       {theta_deg: 20, phi_deg: 180, half_theta_deg: 14, half_phi_deg: 60, growth_deg: 0}
  top_left:    {theta_deg: 42, phi_deg: 100, half_theta_deg: 14, half_phi_deg: 25, growth_deg: 0}
  top_right:   {theta_deg: 42, phi_deg: -100, half_theta_deg: 14, half_phi_deg: 25, growth_deg: 0}
  back_left:   {theta_deg: 58, phi_deg: 140, half_theta_deg: 12, half_phi_deg: 20, growth_deg: 0}
  back_right:  {theta_deg: 58, phi_deg: -140, half_theta_deg: 12, half_phi_deg: 20, growth_deg: 0}
tangle:
  initial: [0.1, 0.9]
  spray_threshold: 0.5       # the plan sprays a section first when it starts at least this tangled
  spray_factor: 0.5
  snag_scale: 0.6
  stroke_relief: 0.5
  comb_reduction: 0.5
  sprayed_reduction: 0.8
  smooth_snag_scale: 0.3
  smooth_reduction: 0.3
  clog_probability: 0.03
stroke:
  span: 0.8                  # ideal stroke over 80 % of the section's extent along the hair
  min_length_m: 0.015
  direction_tolerance_rad: 0.6
perception:
  passes: 16
  view_sigma: 0.6
  detector_sigma: 0.08
  stroke_sigma_m: 0.004      # [m] per end at view 1, untangled
  stroke_bias: 1.0
  tangle_gain: 1.5
  max_stroke_variance_m2: 6.0e-5
  max_comb_tangle: 0.6
execution:
  approach_clearance_m: 0.04
  contact_clearance_m: 0.005
  smooth_clearance_m: 0.01
  spray_distance_m: 0.1
  waypoints: 5
  cart_speed_cap_m_s: 0.1
  dt_s: 0.02
  max_step_m: 0.01
  max_rot_step_rad: 0.1
  max_joint_step_rad: 0.3    # a larger jump between 1 cm steps is a branch switch
  ik_restarts: 80
  ik_max_iters: 150
render:
  size_px: 160
  px_per_m: 800              # the 160 px image spans 0.2 m
  hair_colour: [90, 60, 35]
  highlight_colour: [200, 150, 80]
  background_colour: [235, 235, 235]
