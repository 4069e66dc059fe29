# Defaults of the assembly domain. A run's domain.options are merged over these key by key
# (lists, e.g. `parts`, replace lists). Positions are in the arm's base_link [m]; the table's top
# is the plane z = table.top_z_m and every axis of table and fixture is parallel to the base's.
skills:
  pick: "Grasp the part from the table at its estimated pose."
  align: "Hold the part above its hole at the estimated alignment point."
  insert: "Lower the part into its hole at the (re-)estimated insertion point."
  fasten: "Drive the screw / fasten the bracket seated in its hole."
  verify: "Check that the part sits in its hole; re-seat it when it does not."
queries:
  mark_alignment:            # hard, task-assistive for every skill that needs a point (not verify)
    q_d: 2
    q_rd: 2
    impact: 1.0
    assists: [pick, align, insert, fasten]
    form: points
  confirm_alignment:         # easy, task-assistive for verify
    q_d: 1
    q_rd: 1
    impact: 0.5
    assists: [verify]
    form: yes_no
  choose_part:               # easy, engagement-only
    q_d: 1
    q_rd: 1
    impact: 0.5
    assists: []
    form: choice
prompts:
  mark_alignment:
    pick: "Tap the centre of the part to grasp"
    align: "Tap the centre of the target hole"
    insert: "Tap the centre of the target hole"
    fasten: "Tap the centre of the screw / bracket to fasten"
  confirm_alignment: "Does the part sit properly in its hole?"
  choose_part: "Which part should I assemble next?"
# Part kinds: footprint, whether the part's yaw matters (keyed), tolerances and estimator errors.
# Estimator errors per axis: bias_m shared by the estimates of one attempt, spread_m drawn per
# estimate (likewise yaw_bias_rad, yaw_spread_rad).
part_kinds:
  peg:
    shape: cylinder
    size_m: [0.02, 0.02, 0.05]     # footprint length, width (diameter for a cylinder), height [m]
    keyed: false
    needs_fasten: false
    clearance_m: 0.0025            # largest lateral error that still goes in [m]
    yaw_tolerance_rad: 3.1416      # largest yaw error that still goes in (unused when not keyed)
    grasp_tolerance_m: 0.008       # largest grasp-point error that still holds the part [m]
    driver_tolerance_m: 0.0        # unused: a peg is not fastened
    bias_m: 0.0012
    spread_m: 0.0015
    yaw_bias_rad: 0.03
    yaw_spread_rad: 0.04
    colour: [200, 60, 50]
  bracket:
    shape: box
    size_m: [0.05, 0.02, 0.012]
    keyed: true
    needs_fasten: true
    clearance_m: 0.003
    yaw_tolerance_rad: 0.1
    grasp_tolerance_m: 0.01
    driver_tolerance_m: 0.004
    bias_m: 0.0014
    spread_m: 0.0016
    yaw_bias_rad: 0.045
    yaw_spread_rad: 0.04
    colour: [60, 110, 200]
  screw:
    shape: cylinder
    size_m: [0.008, 0.008, 0.025]
    keyed: false
    needs_fasten: true
    clearance_m: 0.0018
    yaw_tolerance_rad: 3.1416
    grasp_tolerance_m: 0.004
    driver_tolerance_m: 0.003
    bias_m: 0.0009
    spread_m: 0.0012
    yaw_bias_rad: 0.03
    yaw_spread_rad: 0.04
    colour: [200, 180, 60]
# Parts on the table: name, kind, position (x, y) [m] and yaw [rad] of the footprint's centre,
# the fixture hole it goes into.
parts:
  - {name: peg_1, kind: peg, position: [0.40, -0.22], yaw: 0.0, hole: peg_hole}
  - {name: bracket_1, kind: bracket, position: [0.45, 0.22], yaw: 0.3, hole: bracket_slot}
  - {name: screw_1, kind: screw, position: [0.33, 0.18], yaw: 0.0, hole: screw_hole}
table:
  centre: [0.40, 0.0]        # (x, y) of the table's centre [m]
  size_m: [0.7, 0.9, 0.04]   # length (x), width (y), thickness [m]
  top_z_m: 0.0               # height of the table's top [m]
  colour: [140, 105, 75]
fixture:
  centre: [0.50, 0.0]        # (x, y) of the fixture block's centre [m]
  size_m: [0.12, 0.24, 0.03] # length (x), width (y), height [m]
  colour: [170, 170, 175]
  hole_colour: [40, 40, 45]
  holes:                     # offset (x, y) from the fixture's centre [m] and yaw [rad]
    peg_hole: {offset: [0.0, -0.07], yaw: 0.0}
    bracket_slot: {offset: [0.0, 0.0], yaw: 0.0}
    screw_hole: {offset: [0.0, 0.07], yaw: 0.0}
perception:                  # the ensemble pose estimator and its binary confidence
  estimates: 16              # ensemble members (noisy estimates) per attempt
  view_sigma: 0.5            # log-normal sigma of the per-attempt view difficulty
  max_point_variance_m2: 6.0e-6    # C = 1 needs the estimates' point variance at most this [m^2]
  max_yaw_variance_rad2: 0.0036    # ... and, for a keyed part, the yaw variance at most this [rad^2]
  skill_noise_scale:         # errors scale by skill: the close-range views of insert/fasten/verify
    pick: 1.0
    align: 1.0
    insert: 0.7
    fasten: 0.8
    verify: 0.8
execution:                   # arm motions, every attempt from the home pose
  tool_frame: utensil_tip    # the registered robot's tool frame, taken as the gripper's TCP
  approach_height_m: 0.10    # approach poses this far above the contact pose [m]
  hover_height_m: 0.02       # align: the part's bottom this far above the fixture [m]
  insert_depth_m: 0.015      # how deep a part goes into its hole [m]
  fasten_turn_rad: 3.1416    # driver turn when fastening [rad]
  settle_sigma_m: 0.0007     # std per axis of how a released part settles in its hole [m]
  inspect_height_m: 0.12     # verify: the camera's height above the part [m]
  cart_speed_cap_m_s: 0.1    # tool speed limit [m/s]
  dt_s: 0.02                 # trajectory sample spacing [s]
  max_step_m: 0.01           # Cartesian interpolation step [m]
  max_rot_step_rad: 0.1      # Cartesian interpolation step in orientation [rad]
render:                      # the top-down image of the fixture around a hole
  image_px: 160              # side of the square image [px]
  px_per_m: 2000             # image scale [px/m]: the image spans 0.08 m
  estimate_colour: [60, 200, 90]   # the outline of where the robot would put the part
