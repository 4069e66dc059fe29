# The paper's user study (configs/study_paper.yaml) with its gaze analysis: the participant's
# consent to the camera, a gaze calibration (look at the robot, the plate, the tablet) before the
# first method, the head pose of every camera frame during each run, and the paper's two gaze
# tables from `empc study gaze`. docs/study.md (Gaze) explains every key.
#
#   empc study run configs/study_paper_gaze.yaml --out out/study_gaze --participant P01 --ui
#   empc study run configs/study_paper_gaze.yaml --out out/study_gaze --simulated 10   # synthetic head poses
#   empc study gaze out/study_gaze --out out/study_gaze_report
name: paper_user_study_gaze
run:                               # the base run config, merged over the run defaults
  domain:
    name: feeding
    options: {model: embodied}     # the plate is the between-subject factor below
  responder:
    name: tablet                   # the participant's own tablet (--simulated replaces it)
    options: {on_timeout: wait}
  task: {steps: 10, max_retries: 2}   # 10 food items, up to tau_r = 2 retries each
  seed: 1                          # + the participant's number: both methods see the same world
conditions:
  - {name: WorkloadAware, policy: {name: workload_aware}}
  - {name: E-MPC, policy: {name: empc}}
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
  after_condition: [paper_post_method]   # also available: nasa_tlx_raw, nasa_tlx_weighted, sus
  after_study: [paper_post_study]
simulated:                         # --simulated N: the population of docs/study.md
  impacts: {draw_points: [0.6, 1.0], shape_mcq: [0.3, 0.7]}
  g_des: [0.5, 0.9]
  tau_w: [0.3, 0.8]
  calibration_noise: 0.1
  rating_noise: 0.6
  person_bias: 0.4
  seed: 0
gaze:                              # the camera (docs/study.md, Gaze)
  camera: 0                        # OpenCV device number: the lab computer's first webcam
  fps: 15                          # frames read and estimated per second (the live path keeps >= 10)
  record_video: false              # true: also keep the video, when the participant agrees
  calibration_seconds: 4           # looking at each target
  targets: [robot, plate, tablet]  # the paper's task objects
  threshold: 0.3                   # |g_t - g_des| above it is "deviated" (the paper's)
  simulated:                       # --simulated N: synthetic head poses (docs/study.md states the model)
    frames_per_step: 30
