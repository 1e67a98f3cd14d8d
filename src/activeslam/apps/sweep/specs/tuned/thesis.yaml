# The `thesis` objective's best configuration from `activeslam tune objectives` (issue 18):
# the best of the trials that reached the full 100k-step budget, by its greedy protocol-v2
# return at 100k (docs/results/tuning.md). Picked when the search had stopped with 22 of
# its 24 trials started and 4 at the full budget (its state was lost with a machine); the
# search finished later over its kept records (24 trials, 6 at 100k), and this is still
# its best. Written by the search's own rule (best.yaml).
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
