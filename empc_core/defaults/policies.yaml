# Default options of the built-in policies [paper-notes §4, §6]; a run's policy.options are
# merged over these.
empc: &empc
  horizon: 5           # L, cut at the end of the task
  lambda_w: 100.0      # weight of the workload penalty
no_workload_cst: *empc
no_engagement_track: *empc
no_fake_queries: *empc
transparent_empc: *empc   # E-MPC without engagement-only questions (docs/domains.md)
workload_aware:
  gamma_scale: 1.0     # the study chooses it per condition from its grid
