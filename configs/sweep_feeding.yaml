# A sweep over the paper study's abstract feeding model (docs/sweeps.md):
#   empc sweep configs/sweep_feeding.yaml --out out/sweep_feeding [--executor dask --workers 2]
# 3 personas × 2 policies × 5 decay rates drawn log-uniformly = 30 points, 30 seeded rollouts each.
base:
  domain: {name: feeding, options: {model: abstract, p_success: 0.8}}
  user: {impacts: {draw_points: 1.0, shape_mcq: 0.5}}
rollouts: 30
mode: grid
seed: 0
sweep:
  user.g_des: [0.2, 0.5, 0.8]
  policy.name: [empc, random]
  engagement.lambda_g: {log_uniform: [1/240, 1/15], n: 5}
