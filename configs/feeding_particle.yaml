# The feeding run of configs/feeding.yaml with the particle filter as the engagement estimator
# (docs/model.md, "Engagement estimators"): the simulated user gives the signals the filter
# weighs (response times, correctness, a self-report every 5 steps), and its true decay and
# query impacts are not the calibration's. With --estimator-state FILE the filter starts from what
# the same user's last session learned and saves what this one learned:
#
#   empc run configs/feeding_particle.yaml --estimator-state out/me.json   # run it twice: the second starts from the first
domain:
  name: feeding
  options:
    model: embodied
    plate: thanksgiving
policy:
  name: empc
estimator:
  name: particle                   # options: particles (1000), the prior's spreads, observation (docs/model.md)
responder:
  name: simulated_user
  options:
    signals: {report_every: 5}     # the observation model's defaults, a self-report every 5 steps
    true_user: {lambda_g_factor: 2.0, impact_factor: 0.75, g0_range: [0.0, 0.4]}   # not the calibration
user:
  g_des: 0.5
  tau_w: 0.5
  impacts: {draw_points: 1.0, shape_mcq: 0.5}
seed: 1
