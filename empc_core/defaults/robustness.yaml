# `empc robustness`: E-MPC when the calibration is wrong (docs/model.md).
# Users whose true lambda_g and K(q) are the calibrated values times f times their own factors
# (mean-one log-normal, log-sd person_spread, one draw per person; K clipped to [0, 1]), whose
# true g_0 is drawn per run from U(0, 0.4), on tasks of T = 30 steps; the controller knows only
# the calibration (the base's engagement and user.impacts).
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
      true_user: {g0_range: [0.0, 0.4], person_spread: 0.2}   # a person is not their calibration
factors: [0.5, 0.75, 0.9, 1.0, 1.1, 1.25, 1.5, 2.0]   # f: true lambda_g = f·calibrated·person's, true K(q) = clip(f·calibrated·person's)
g_des: [0.5, 0.8]                       # personas
rollouts: 30                            # seeded rollouts per cell and seed set; the same seeds (and true g_0) for every method
seeds: [1000, 1100, 1200]               # the evaluation seed sets (--seed S ...): rollouts S .. S + rollouts - 1
design_seeds: [100, 200, 300, 400, 500, 600, 700, 800, 900]   # every set a design choice saw (the filter's
                                        # variants, its prior, these targets and this grid); never evidence
sessions: 5                             # consecutive sessions of one user, the estimator's profile carried
estimators: [open_loop, particle, true_state]   # E-MPC with each (true_state: the simulated user's true state)
estimator_options: {}                   # per estimator name, e.g. {particle: {particles: 1000}} (its defaults)
baselines:                              # display name -> registered policy (open_loop where it matters)
  NoFakeQueries: no_fake_queries
  Periodic: periodic
  TaskConfidenceAware: task_confidence_aware
interval: 0.9                           # the estimator's interval whose coverage of the true g is reported
targets:                                # decided by the 95 % interval of a paired mean difference alone (docs/model.md)
  true_state_share: 0.90                # at f = 0.5 and 2: particle non-inferior to true_state, margin 10 % of it,
                                        # and superior to open_loop (the interval's lower bound above 0)
  alpha: 0.05                           # the Wilcoxon signed-rank test reported beside each verdict (never deciding it)
  no_harm: 0.01                         # non-inferiority margin: particle − open_loop's lower bound above −1 % of open_loop
  no_harm_factors: [0.9, 1.0, 1.1, 1.25]   # where no harm is asked, in every seed set and pooled
  coverage: [0.85, 0.95]                # the 90 % intervals cover the true g in this share of steps
