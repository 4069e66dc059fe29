# Three conditions, for the omnibus tests: never asking, WorkloadAware, E-MPC; 3 food items.
name: three_study
run:
  domain: {name: feeding, options: {model: embodied, plate: thanksgiving}}
  responder: {name: tablet}
  task: {steps: 3}
  seed: 1
conditions:
  - {name: Never, policy: {name: never_query}}
  - {name: WorkloadAware, policy: {name: workload_aware}}
  - {name: E-MPC, policy: {name: empc}}
calibration:
  - {id: g_des, kind: level, maps_to: g_des, prompt: "How engaged do you want to be in this task?"}
questionnaires:
  after_condition: [paper_post_method]
