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
rollouts: 30                            # seeded rollouts per cell; the same seeds (and true g_0) for every method
sessions: 5                             # consecutive sessions of one user, the estimator's profile carried
estimators: [open_loop, particle, oracle]   # E-MPC with each
estimator_options: {}                   # per estimator name, e.g. {particle: {particles: 1000}} (its defaults)
baselines:                              # display name -> registered policy (open_loop where it matters)
  NoFakeQueries: no_fake_queries
  Periodic: periodic
  TaskConfidenceAware: task_confidence_aware
interval: 0.9                           # the estimator's interval whose coverage of the true g is reported
targets:                                # what the study asks of E-MPC; the report says met or by how much not
  oracle_share: 0.90                    # particle keeps >= this share of oracle Satisfaction at f = 0.5 and 2
  alpha: 0.05                           # particle beats open_loop at f = 0.5 and 2 with p < alpha
  no_harm: 0.02                         # at f = 1 particle within this relative distance of open_loop
  coverage: [0.85, 0.95]                # the 90 % intervals cover the true g in this share of steps
