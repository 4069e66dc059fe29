# The paper's user study with a third method, transparent E-MPC (policy transparent_empc: E-MPC
# without the engagement-only questions, docs/domains.md), and the feeding domain's transparent
# interactions offered to every method: per participant the paper's four
# calibration questions, then WorkloadAware, E-MPC and transparent E-MPC on the same plate (the
# order by a Williams design for three methods: six orders, the plate crossed with them, a
# complete block of 12 participants), the paper's five questions and two on transparency after
# each method, the preferred method and comments at the end. Everything else is
# configs/study_paper.yaml's; docs/study.md explains every key.
#
#   empc study run configs/study_transparent.yaml --out out/study_t --participant P01 --ui   # a person
#   empc study run configs/study_transparent.yaml --out out/study_t --simulated 12           # rehearsal
#   empc study analyze out/study_t --out out/study_t_report
name: transparent_user_study
run:                               # the base run config, merged over the run defaults
  domain:
    name: feeding
    options:
      model: embodied              # the plate is the between-subject factor below
      queries:                     # configs/feeding_transparent.yaml's three transparent interactions,
        which_next: {q_d: 1, q_rd: 1, impact: 0.6, form: choice, effect: plan}            # for every method,
        bite_size: {q_d: 0.5, q_rd: 0.5, impact: 0.4, form: choice, effect: parameter}   # so that E-MPC and
        explain_next: {q_d: 0.2, q_rd: 0.2, impact: 0.2, form: explanation, effect: none}  # transparent E-MPC
                                   # differ only in the shape question; their K(q) are assumptions (docs/model.md)
  responder:
    name: tablet                   # the participant's own tablet (--simulated replaces it)
    options: {on_timeout: wait}
  task: {steps: 10, max_retries: 2}   # 10 food items, up to tau_r = 2 retries each
  seed: 1                          # + the participant's number: both methods see the same world
conditions:
  - {name: WorkloadAware, policy: {name: workload_aware}}
  - {name: E-MPC, policy: {name: empc}}
  - {name: Transparent-E-MPC, policy: {name: transparent_empc}}
between:
  key: domain.options.plate
  levels: [thanksgiving, fruit_salad]
counterbalance: williams
calibration:                       # the appendix's four questions, verbatim
  - id: impact_draw_points
    kind: level
    demo: draw_points
    maps_to: impacts.draw_points   # K(q) of the drawing question = answer / 100
    prompt: How engaged would you feel if you keep interacting with the robot by answering this type of drawing-based questions?
    note: "0 % means not engaged at all, 100 % fully engaged."
  - id: impact_shape_mcq
    kind: level
    demo: shape_mcq
    maps_to: impacts.shape_mcq     # K(q) of the food-shape question = answer / 100
    prompt: How engaged would you feel if you keep interacting with the robot by answering this type of food shape questions?
    note: "0 % means not engaged at all, 100 % fully engaged."
  - id: g_des
    kind: level
    maps_to: g_des                 # the desired engagement g_des = answer / 100
    prompt: How engaged do you want to be in this task?
    note: Your answer would change how often you are asked by the robot and the type of questions.
  - id: tau_w
    kind: level
    maps_to: tau_w                 # the workload threshold tau_w = answer / 100
    prompt: What is the largest workload you can accept in this task?
    note: 10 % roughly corresponds to asking you once in 5 minutes to show on a picture where to pick up the food, 100 % roughly corresponds to asking you that 10 times in 5 minutes.
questionnaires:
  after_condition:                 # also available: nasa_tlx_raw, nasa_tlx_weighted, sus
    - paper_post_method
    - name: transparency           # did the questions seem to matter (the paper's deception concern)
      items:
        - id: questions_mattered
          kind: rating
          prompt: How much did the robot's questions seem to matter for picking up your food?
          anchors: [Not at all, Slightly, Moderately, Very, Extremely]
        - id: asked_for_nothing
          kind: yes_no
          prompt: Did the robot ask you something whose answer it did not use?
  after_study: [paper_post_study]
simulated:                         # --simulated N: the population of docs/study.md
  impacts: {draw_points: [0.6, 1.0], shape_mcq: [0.3, 0.7]}
  g_des: [0.5, 0.9]
  tau_w: [0.3, 0.8]
  calibration_noise: 0.1
  rating_noise: 0.6
  person_bias: 0.4
  seed: 0
