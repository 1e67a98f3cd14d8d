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
