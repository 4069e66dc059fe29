# tests/study/short_study.yaml with the camera: consent, a gaze calibration and head poses per run
# (synthetic for simulated participants, the paper's hit rates by default).
name: gaze_study
run:
  domain: {name: feeding, options: {model: embodied}}
  responder: {name: tablet, options: {on_timeout: wait, lock_ms: 0}}
  task: {steps: 3, max_retries: 2}
  seed: 1
conditions:
  - {name: WorkloadAware, policy: {name: workload_aware}}
  - {name: E-MPC, policy: {name: empc}}
between: {key: domain.options.plate, levels: [thanksgiving, fruit_salad]}
calibration:
  - {id: impact_draw_points, kind: level, demo: draw_points, maps_to: impacts.draw_points, prompt: "How engaged would you feel answering drawing questions?"}
  - {id: g_des, kind: level, maps_to: g_des, prompt: "How engaged do you want to be in this task?"}
questionnaires:
  after_condition: [paper_post_method]
  after_study: [paper_post_study]
simulated:
  impacts: {draw_points: [0.6, 1.0], shape_mcq: [0.3, 0.7]}
gaze:
  record_video: true
  simulated: {frames_per_step: 40}
