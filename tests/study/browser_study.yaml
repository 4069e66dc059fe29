# The browser test's study: two calibration items, one run without questions, its questionnaire.
name: browser_study
run:
  domain: {name: feeding, options: {model: embodied}}
  driver: {name: simulated, options: {speed: 20}}   # a participant's run moves in real time: 20 times faster here
  responder: {name: tablet, options: {on_timeout: wait, lock_ms: 300, port: 0}}
  task: {steps: 2, max_retries: 2}
  seed: 1
conditions:
  - {name: Autonomous, policy: {name: never_query}}
  - {name: E-MPC, policy: {name: empc}}
between: {key: domain.options.plate, levels: [thanksgiving, fruit_salad]}
calibration:
  - {id: impact_draw_points, kind: level, demo: draw_points, maps_to: impacts.draw_points, prompt: "How engaged would you feel if you keep interacting with the robot by answering this type of drawing-based questions?"}
  - {id: g_des, kind: level, maps_to: g_des, prompt: "How engaged do you want to be in this task?", note: "Your answer would change how often you are asked by the robot and the type of questions."}
questionnaires:
  after_condition: [paper_post_method]
  after_study: [paper_post_study]
