objective: thesis-inside
trial: c6fcb_00000
steps: 100000
final_return: 1847.5233884664528
overrides:
  a2c:
    adam_lr: 0.0006505343586220125
    kl_weight: 0.001
    nll_eps: 0.00010790840445381394
    nll_weight: 0.18789852661499487
    normalize_advantages: true
    objective: thesis-inside
  network:
    rho_init: -8.795132380319027
