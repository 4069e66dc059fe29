# Defaults of the feeding domain [paper-notes §1, §6]. A run's domain.options are merged over
# these.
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
    answer_kind: choice
  draw_points:               # hard, task-assistive for every skill
    q_d: 2
    q_rd: 2
    impact: 1.0
    assists: [skewer, scoop, twirl]
    answer_kind: points
prompts:
  shape_mcq: "What shape is this food?"
  draw_points:
    skewer: "Draw the skewer point and angle"
    scoop: "Draw the start and end of the scoop"
    twirl: "Draw the twirl point and angle"
shapes: [round, square, long, irregular]
confidence:
  model: abstract            # a noisy binary estimate of the attempt's true outcome
  tpr: 0.9                   # P(C = 1 | the attempt would succeed)
  fpr: 0.1                   # P(C = 1 | the attempt would fail)
p_success: 0.8               # P(a skill succeeds without asking)
p_assisted: 1.0              # P(success | a task-assistive answer was used)
# Food items a plan draws from when no plate is given: name, skill, shape.
foods:
  - {name: broccoli, skill: skewer, shape: irregular}
  - {name: carrot, skill: skewer, shape: long}
  - {name: cantaloupe, skill: skewer, shape: square}
  - {name: mashed_potato, skill: scoop, shape: round}
  - {name: rice, skill: scoop, shape: irregular}
  - {name: spaghetti, skill: twirl, shape: long}
