# Defaults of every run: the paper's numbers as read in paper-notes.md (sections in brackets).
# A run config is merged over this file key by key; lists replace lists.
task:
  steps: 10            # T, planning steps per run [§6]
  max_retries: 2       # tau_r, retries after a first failure [§5]
  tau_c: 0.5           # tau_c, confidence threshold of the task-success constraint [§6]
engagement:
  lambda_g: 0.016666666666666666   # lambda_g = 1/60 [1/s] [§2]
  seconds_per_step: 30.0           # [s] per task step [§2]
  g0: 0.1                          # initial engagement [§2]
workload:
  horizon: 10          # H, steps of history that count [§3]
  weights: 0.025       # w_j = [0.025, 0.025] for every lag j < H; or a list per lag [§3]
  bias: 0.0            # gamma*w_init + w_0 [§3]
user:
  g_des: 0.5
  tau_w: 0.5
  impacts: {}          # K(q) per query type; the domain's defaults when absent
  g_des_schedule: []   # [{step: 4, g_des: 0.3}, ...]
  schedule_overrides_user: false   # true: a scripted change applies even after the user chose
policy:
  name: empc
responder:
  name: simulated_user
observers: []
seed: 0
safety:
  require_stop_device: null   # null: hold the run while no tablet can press Stop when the tablet is the responder
