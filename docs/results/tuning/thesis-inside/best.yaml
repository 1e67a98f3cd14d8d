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
