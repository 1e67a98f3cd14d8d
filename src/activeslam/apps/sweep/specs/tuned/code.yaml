# The `code` objective's best configuration from `activeslam tune objectives` (issue 18):
# the best of the trials that reached the full 100k-step budget, by its greedy protocol-v2
# return at 100k (docs/results/tuning.md). All 24 trials ran (6 to the full budget).
# Written by the search's own rule (best.yaml).
objective: code
trial: 66aa2_00020
steps: 100000
final_return: 2336.532448062512
overrides:
  a2c:
    adam_lr: 0.00018455689386237903
    kl_weight: 1.0e-05
    nll_eps: 0.007031699770378616
    nll_weight: 0.09119601211802476
    normalize_advantages: true
    objective: code
  network:
    rho_init: -4.990597106408461
