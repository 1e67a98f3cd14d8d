objective: thesis
trial: ee260_00001
steps: 100000
final_return: 1701.202916112648
overrides:
  a2c:
    adam_lr: 0.0008611373451405443
    kl_weight: 0.001
    nll_eps: 0.0012225031390095309
    nll_weight: 0.6691310059954051
    normalize_advantages: false
    objective: thesis
  network:
    rho_init: -5.352517195080008
