# Food types and plate presets of the embodied feeding model (`model: embodied`).
#
# food_types: the colour a food is drawn in [RGB 0-255] and how well the skill-parameter
#   estimator handles it: bias_* is the error shared by all stochastic passes of one estimate
#   (averaging cannot remove it), dropout_* the spread of one pass about it (what Monte-Carlo
#   dropout measures); standard deviations per axis, [m] and [rad], at an ordinary view.
#   Slippery, soft and irregular foods get larger errors.
# plates: centre (x, y, z) [m] in the arm's base_link (plate axes parallel to the base's), radius
#   [m], and items: name, food (a food type), shape (round | square | long | irregular),
#   size (length, width) [m], pose (x [m], y [m], yaw [rad]) in the plate frame, and the skill
#   the item needs (skewer | scoop | twirl). Every item must be reachable and on its plate.
food_types:
  turkey:          {colour: [205, 160, 110], bias_m: 0.0030, dropout_m: 0.0012, angle_bias_rad: 0.12, angle_dropout_rad: 0.05}
  mashed_potato:   {colour: [240, 226, 185], bias_m: 0.0030, dropout_m: 0.0012, angle_bias_rad: 0.20, angle_dropout_rad: 0.08}
  green_beans:     {colour: [70, 140, 60],   bias_m: 0.0020, dropout_m: 0.0012, angle_bias_rad: 0.12, angle_dropout_rad: 0.05}
  stuffing:        {colour: [150, 100, 55],  bias_m: 0.0045, dropout_m: 0.0022, angle_bias_rad: 0.25, angle_dropout_rad: 0.10}
  cranberry_sauce: {colour: [160, 20, 45],   bias_m: 0.0030, dropout_m: 0.0016, angle_bias_rad: 0.20, angle_dropout_rad: 0.08}
  carrots:         {colour: [240, 130, 30],  bias_m: 0.0020, dropout_m: 0.0012, angle_bias_rad: 0.12, angle_dropout_rad: 0.05}
  noodles:         {colour: [235, 205, 120], bias_m: 0.0050, dropout_m: 0.0015, angle_bias_rad: 0.30, angle_dropout_rad: 0.08}
  melon:           {colour: [245, 170, 90],  bias_m: 0.0025, dropout_m: 0.0012, angle_bias_rad: 0.12, angle_dropout_rad: 0.05}
  grapes:          {colour: [150, 190, 80],  bias_m: 0.0030, dropout_m: 0.0016, angle_bias_rad: 0.20, angle_dropout_rad: 0.08}
  strawberry:      {colour: [210, 30, 45],   bias_m: 0.0035, dropout_m: 0.0016, angle_bias_rad: 0.20, angle_dropout_rad: 0.08}
  pineapple:       {colour: [250, 215, 70],  bias_m: 0.0025, dropout_m: 0.0012, angle_bias_rad: 0.12, angle_dropout_rad: 0.05}
  kiwi:            {colour: [110, 170, 40],  bias_m: 0.0030, dropout_m: 0.0014, angle_bias_rad: 0.20, angle_dropout_rad: 0.08}
  banana:          {colour: [245, 232, 170], bias_m: 0.0030, dropout_m: 0.0014, angle_bias_rad: 0.20, angle_dropout_rad: 0.08}
  blueberries:     {colour: [60, 60, 130],   bias_m: 0.0040, dropout_m: 0.0020, angle_bias_rad: 0.25, angle_dropout_rad: 0.10}
plates:
  thanksgiving:              # a dinner plate: six portions around a pile of buttered noodles
    centre: [0.45, 0.0, 0.02]
    radius: 0.13
    items:
      - {name: turkey,          food: turkey,          shape: square,    size: [0.055, 0.040], pose: [0.078, 0.0, 1.571],     skill: skewer}
      - {name: mashed_potato,   food: mashed_potato,   shape: round,     size: [0.060, 0.050], pose: [0.039, 0.068, 0.524],   skill: scoop}
      - {name: green_beans,     food: green_beans,     shape: long,      size: [0.075, 0.012], pose: [-0.040, 0.069, 2.618],  skill: skewer}
      - {name: stuffing,        food: stuffing,        shape: irregular, size: [0.050, 0.045], pose: [-0.078, 0.0, 0.3],      skill: scoop}
      - {name: cranberry_sauce, food: cranberry_sauce, shape: round,     size: [0.040, 0.035], pose: [-0.040, -0.069, 0.0],   skill: scoop}
      - {name: carrots,         food: carrots,         shape: long,      size: [0.050, 0.016], pose: [0.040, -0.069, 0.524],  skill: skewer}
      - {name: noodles,         food: noodles,         shape: irregular, size: [0.060, 0.050], pose: [0.0, 0.0, 0.8],         skill: twirl}
  fruit_salad:               # a side plate of fruit, with a pile of blueberries in the middle
    centre: [0.45, 0.0, 0.02]
    radius: 0.11
    items:
      - {name: melon,       food: melon,       shape: square,    size: [0.030, 0.028], pose: [0.065, 0.0, 0.2],      skill: skewer}
      - {name: grapes,      food: grapes,      shape: round,     size: [0.022, 0.019], pose: [0.033, 0.056, 1.0],    skill: skewer}
      - {name: strawberry,  food: strawberry,  shape: irregular, size: [0.035, 0.030], pose: [-0.033, 0.056, 2.0],   skill: skewer}
      - {name: pineapple,   food: pineapple,   shape: square,    size: [0.038, 0.020], pose: [-0.065, 0.0, 1.571],   skill: skewer}
      - {name: kiwi,        food: kiwi,        shape: round,     size: [0.040, 0.038], pose: [-0.033, -0.056, 0.0],  skill: skewer}
      - {name: banana,      food: banana,      shape: round,     size: [0.030, 0.030], pose: [0.033, -0.056, 0.0],   skill: skewer}
      - {name: blueberries, food: blueberries, shape: irregular, size: [0.045, 0.040], pose: [0.0, 0.0, 0.5],        skill: scoop}
