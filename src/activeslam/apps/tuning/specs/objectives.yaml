# Issue 18's search: can the thesis's own objectives learn? For each of the thesis objective
# (eq 3.3, KL outside the advantage weighting), the same with the KL inside, and the public
# code's objective, 24 configurations sampled from the space below, each trained up to 100k
# steps on circuit2 and scored by a greedy protocol-v2 evaluation every 25k steps; ASHA
# stops the trials clearly behind.
objectives: [thesis, thesis-inside, code]
trials: 24
seed: 0
max_steps: 100000
report_every: 25000
grace_steps: 25000
reduction_factor: 3
space:
  a2c.nll_weight: {loguniform: [0.01, 1.0]}
  a2c.kl_weight: {choice: [1.0e-5, 1.0e-3]}      # 1/N with N = 100k steps, and the code's
  network.rho_init: {uniform: [-9.0, -4.0]}
  a2c.nll_eps: {loguniform: [1.0e-4, 1.0e-2]}     # the covariance jitter (code: 1e-3 I)
  a2c.adam_lr: {loguniform: [1.0e-4, 1.0e-3]}
  a2c.normalize_advantages: {choice: [true, false]}
train:
  world: circuit2
  config: shipped
evaluate:
  protocol: v2
  epochs: 8
  epoch_steps: 1500
  robots: 8
