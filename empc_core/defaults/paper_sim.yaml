# The paper's simulation study (section VII and appendix; paper-notes §6).
# `empc reproduce --out DIR` runs it: every method on every condition of the grid, with the same
# seeded rollouts for every method, then writes the CSVs, the figures and report.md.
base:                           # one run; merged over empc_core/defaults/run.yaml
  domain:
    name: feeding               # the abstract confidence model (TPR 0.9, FPR 0.1)
  responder:
    name: simulated_user
  user:
    impacts: {draw_points: 1.0, shape_mcq: 0.5}
rollouts: 30                    # seeded rollouts per condition (the paper ran 3)
grid:
  g_des: [0.2, 0.5, 0.8]
  p_success: [0.6, 0.7, 0.8, 0.9, 1.0]
  tau_w: [0.25, 0.5, 0.75, 1.0]
p_success_key: domain.options.p_success
methods:                        # display name -> registered policy (and a tuned option)
  EMPC: {policy: empc}
  NoWorkloadCst: {policy: no_workload_cst}
  NoEngagementTrack: {policy: no_engagement_track}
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
table1: {p_success: 0.8, tau_w: 0.5}
fig3b: {g_des: 0.8}
fig4a: [EMPC, NoFakeQueries]
fig4b: [EMPC, Random, Periodic]
appendix:
  query_impact:                 # A2: impact of the hard query; the easy one gets half
    method: EMPC
    hard: draw_points
    easy: shape_mcq
    values: [0.25, 0.5, 0.75, 1.0]
  lambda_g:                     # A3: engagement decay rate [1/s]
    method: EMPC
    values: [0.004166666666666667, 0.008333333333333333, 0.016666666666666666, 0.03333333333333333, 0.06666666666666667]
# The paper's Table I (p_success 0.8, tau_w 0.5), compliance as a fraction.
paper_table1:
  - {g_des: 0.2, method: EMPC, engagement_acc: 0.910, workload_compliance: 1.000, satisfaction: 0.933}
  - {g_des: 0.2, method: NoWorkloadCst, engagement_acc: 0.910, workload_compliance: 1.000, satisfaction: 0.933}
  - {g_des: 0.2, method: NoEngagementTrack, engagement_acc: 0.862, workload_compliance: 1.000, satisfaction: 0.880}
  - {g_des: 0.5, method: EMPC, engagement_acc: 0.917, workload_compliance: 1.000, satisfaction: 0.942}
  - {g_des: 0.5, method: NoWorkloadCst, engagement_acc: 0.919, workload_compliance: 0.9762, satisfaction: 0.922}
  - {g_des: 0.5, method: NoEngagementTrack, engagement_acc: 0.594, workload_compliance: 1.000, satisfaction: 0.607}
  - {g_des: 0.8, method: EMPC, engagement_acc: 0.720, workload_compliance: 0.9722, satisfaction: 0.730}
  - {g_des: 0.8, method: NoWorkloadCst, engagement_acc: 0.786, workload_compliance: 0.500, satisfaction: 0.382}
  - {g_des: 0.8, method: NoEngagementTrack, engagement_acc: 0.300, workload_compliance: 1.000, satisfaction: 0.307}
table1_tolerance: 0.10
significance_level: 0.05
