# `empc robustness`: E-MPC when the calibration is wrong (docs/model.md).
# Users whose true lambda_g and K(q) are the calibrated values times f (K clipped to [0, 1]),
# whose true g_0 is drawn per run from U(0, 0.4), on tasks of T = 30 steps; the controller
# knows only the calibration (the base's engagement and user.impacts).
base:                                   # one run; merged over empc_core/defaults/run.yaml
  domain:
    name: feeding                       # the paper study's abstract model
    options: {p_success: 0.8}
  task: {steps: 30}
  user:
    tau_w: 0.5
    impacts: {draw_points: 1.0, shape_mcq: 0.5}
  responder:
    name: simulated_user
    options:
      signals: {report_every: 5}        # the observation model's defaults, a self-report every 5 steps
      true_user: {g0_range: [0.0, 0.4]}
factors: [0.5, 0.75, 1.0, 1.5, 2.0]     # f: true lambda_g = f·calibrated, true K(q) = clip(f·calibrated)
g_des: [0.5, 0.8]                       # personas
rollouts: 30                            # seeded rollouts per cell and seed set; the same seeds (and true g_0) for every method
seeds: [100, 200, 300]                  # the first seed of each seed set (--seed S ...): rollouts S .. S + rollouts - 1
sessions: 5                             # consecutive sessions of one user, the estimator's profile carried
estimators: [open_loop, particle, true_state]   # E-MPC with each (true_state: the simulated user's true state)
estimator_options: {}                   # per estimator name, e.g. {particle: {particles: 1000}} (its defaults)
baselines:                              # display name -> registered policy (open_loop where it matters)
  NoFakeQueries: no_fake_queries
  Periodic: periodic
  TaskConfidenceAware: task_confidence_aware
interval: 0.9                           # the estimator's interval whose coverage of the true g is reported
targets:                                # what the study asks of E-MPC, in every seed set; the report says met or by how much not
  true_state_share: 0.90                # at f = 0.5 and 2 particle's Satisfaction >= this share of E-MPC's with the true state
  alpha: 0.05                           # the paired tests' level: particle above open_loop at f = 0.5 and 2; at f = 1,
                                        # pooled over the seed sets, not significantly below it
  no_harm: 0.01                         # at f = 1 particle not below open_loop by more than this share in any cell
  coverage: [0.85, 0.95]                # the 90 % intervals cover the true g in this share of steps
