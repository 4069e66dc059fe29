# Defaults of the feeding domain [paper-notes §1, §6]. A run's domain.options are merged over
# these, and over the food types of plates.yaml (`food_types`).
model: abstract              # abstract: the paper's simulation study; embodied: a plate, an arm, perception
skills:
  skewer: "Skewer the item: the interaction point and the utensil roll angle."
  scoop: "Scoop the item: the start and end points of the scooping trajectory."
  twirl: "Twirl the item: the interaction point and the utensil roll angle."
queries:
  shape_mcq:                 # easy, engagement-only
    q_d: 1
    q_rd: 1
    impact: 0.5
    assists: []
    form: choice
  draw_points:               # hard, task-assistive for every skill
    q_d: 2
    q_rd: 2
    impact: 1.0
    assists: [skewer, scoop, twirl]
    form: points
prompts:
  shape_mcq: "What shape is this food?"
  draw_points:
    skewer: "Tap where the fork should go in"
    scoop: "Tap where the spoon should start, then where it should end"
    twirl: "Tap where the fork should go in to twirl"
  # the transparent interactions (empc_feeding/interactions.py), asked only when a config
  # declares them under queries (configs/feeding_transparent.yaml); {item}: the item in plain words
  which_next: "Which one next?"
  bite_size: "A smaller or a bigger bite?"
  explain_next: "I'll pick up the {item} next"
  explain_again: "I'll try the {item} again"
shapes: [round, square, long, irregular]
# --- the abstract model -------------------------------------------------------------------
confidence:
  model: abstract            # a noisy binary estimate of the attempt's true outcome
  tpr: 0.9                   # P(C = 1 | the attempt would succeed)
  fpr: 0.1                   # P(C = 1 | the attempt would fail)
p_success: 0.8               # P(a skill succeeds without asking)
p_assisted: 1.0              # P(success | a task-assistive answer was used)
# Food items the abstract model's plans draw from: name, skill, shape.
foods:
  - {name: broccoli, skill: skewer, shape: irregular}
  - {name: carrot, skill: skewer, shape: long}
  - {name: cantaloupe, skill: skewer, shape: square}
  - {name: mashed_potato, skill: scoop, shape: round}
  - {name: rice, skill: scoop, shape: irregular}
  - {name: spaghetti, skill: twirl, shape: long}
# --- the embodied model (model: embodied) -----------------------------------------------
# A plan visits the plate's items in rounds: each round takes every item once, in an order drawn
# per run, and the T steps run through as many rounds as they need.
plate: thanksgiving          # a preset of plates.yaml, or a plate inline (see plates.yaml)
geometry:
  irregular_lobes: 5         # dents around an irregular item's outline
  irregular_lobe_depth: 0.15 # a dent's depth, fraction of the radius
perception:                  # the skill-parameter estimator and its confidence [paper appendix]
  passes: 16                 # Monte-Carlo-dropout passes per estimate
  view_sigma: 0.9            # log-normal sigma of the per-attempt view difficulty
  max_point_variance_m2: 1.6e-5    # C = 1 needs the points' variance at most this [m^2] (~2.9 mm per axis)
  max_angle_variance_rad2: 0.0144  # ... and the roll's variance at most this [rad^2] (0.12 rad)
  mask_check: [skewer, scoop]      # skills whose predicted points must fall in the item's mask
acquisition:                 # what counts as a successful bite
  region_scale:              # acquirable region: the shape shrunk about its centre by this factor
    round: 0.7
    square: 0.7
    long: 0.6
    irregular: 0.75
  angle_tolerance_rad:       # largest roll (scoop: direction) error, modulo pi [rad]
    round: 1.5708            # a round item has no preferred angle
    square: 0.4
    long: 0.35
    irregular: 0.6
  scoop_span: 0.4            # an ideal scoop runs over this fraction of the item's length
  slip_probability: 0.02     # P(a correctly placed bite still falls off the utensil)
execution:                   # arm motions, from the home pose
  approach_height_m: 0.08    # approach pose above the contact point [m]
  contact_height_m: 0.01     # utensil tip above the plate's surface at contact [m]
  twirl_turn_rad: 6.2832     # one full turn about the utensil's axis [rad]
  cart_speed_cap_m_s: 0.1    # utensil-tip speed limit near the user [m/s]
  dt_s: 0.02                 # trajectory sample spacing [s]
  max_step_m: 0.01           # Cartesian interpolation step [m]
  max_rot_step_rad: 0.1      # Cartesian interpolation step in orientation [rad]
  home_rad: null             # the arm's home pose [rad]; null: the Gen3 model's HOME
  end_at_home: false         # each attempt's motion ends back at the home pose
render:                      # the tablet's crop of the plate image
  crop_px: 160               # side of the square crop [px]
  px_per_m: 1600             # image scale [px/m]: the crop spans 0.1 m
  plate_colour: [245, 245, 240]
  table_colour: [140, 105, 75]
