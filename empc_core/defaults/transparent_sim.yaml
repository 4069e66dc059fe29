# The transparency study (issue "beyond questions", docs/domains.md): the paper's E-MPC,
# transparent E-MPC (no engagement-only questions; every interaction whose answer matters) and
# the paper's baselines on the paper's grid, the same seeded rollouts for every method, each
# method paired with E-MPC and with transparent E-MPC by condition and seed.
# The base is the paper's abstract feeding run with the feeding domain's three transparent
# interactions added (their q_d, q_rd and K(q) are assumptions: docs/model.md). Without them
# transparent E-MPC asks exactly what NoFakeQueries asks (docs/domains.md).
# `empc reproduce --transparent --out DIR` runs it; the paper's study (paper_sim.yaml) is not
# changed by it.
base:                           # one run; merged over empc_core/defaults/run.yaml
  domain:
    name: feeding               # the abstract confidence model (TPR 0.9, FPR 0.1)
    options:
      queries:                  # beside the paper's two: configs/feeding_transparent.yaml's three
        which_next: {q_d: 1, q_rd: 1, impact: 0.6, form: choice, effect: plan}            # reorders the plan
        bite_size: {q_d: 0.5, q_rd: 0.5, impact: 0.4, form: choice, effect: parameter}   # the coming bite
        explain_next: {q_d: 0.2, q_rd: 0.2, impact: 0.2, form: explanation, effect: none}  # asks nothing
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
