# The `thesis-inside` objective's best configuration from `activeslam tune objectives`
# (issue 18; eq 3.3 read with the KL inside the advantage weighting): the best of the
# trials that reached the full 100k-step budget, by its greedy protocol-v2 return at 100k
# (docs/results/tuning.md). All 24 trials ran (6 to the full budget). It beat the
# `thesis` pick's 1701, so by the rule stated before the search ended it is trained as the
# study's fifth method. Written by the search's own rule (best.yaml).
objective: thesis-inside
trial: c6fcb_00011
steps: 100000
final_return: 1891.70781610441
overrides:
  a2c:
    adam_lr: 0.0001127252743763667
    kl_weight: 0.001
    nll_eps: 0.0002892573598871279
    nll_weight: 0.0199783185596288
    normalize_advantages: true
    objective: thesis-inside
  network:
    rho_init: -5.018378648563528
