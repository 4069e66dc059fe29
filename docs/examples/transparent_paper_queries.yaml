# The transparency study (empc_core/defaults/transparent_sim.yaml) on the paper's query set alone:
# the task-assistive drawing and the engagement-only shape question, no transparent interaction.
# There transparent E-MPC asks exactly what NoFakeQueries asks (docs/domains.md).
#   empc reproduce --transparent --config docs/examples/transparent_paper_queries.yaml --out out/transparent_paper_queries
base:                           # one run; merged over empc_core/defaults/run.yaml
  domain:
    name: feeding               # the abstract confidence model (TPR 0.9, FPR 0.1), the paper's two queries
  responder:
    name: simulated_user
  user:
    impacts: {draw_points: 1.0, shape_mcq: 0.5}
rollouts: 10                    # seeded rollouts per condition
grid:                           # the paper's personas, success rates and workload limits
  g_des: [0.2, 0.5, 0.8]
  p_success: [0.6, 0.7, 0.8, 0.9, 1.0]
  tau_w: [0.25, 0.5, 0.75, 1.0]
p_success_key: domain.options.p_success
methods:                        # display name -> registered policy (and a tuned option)
  EMPC: {policy: empc}
  TransparentEMPC: {policy: transparent_empc}
  NoFakeQueries: {policy: no_fake_queries}
  AlwaysQuery: {policy: always_query}
  NeverQuery: {policy: never_query}
  TaskConfidenceAware: {policy: task_confidence_aware}
  WorkloadAware:
    policy: workload_aware
    tune:                       # chosen per condition to maximise mean Satisfaction
      option: gamma_scale
      values: [0.0, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 10.0]
  Random: {policy: random}
  Periodic: {policy: periodic}
significance_level: 0.05
