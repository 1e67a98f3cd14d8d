# The thesis's protocol (Tables 4.1/4.2, Figs 4.3-4.8) on the original shipped agents
# (models/original, the pair docs/results/tables were measured on): every epoch
# from spawn 0 with noise-free actuation, Gaussian noise and FGSM at the thesis's levels,
# 200 epochs of 1500 steps per level, three evaluation seeds, greedy actions and (Bayes)
# the uncertainty-aware override with the clean-calibrated threshold, and the baselines.
methods: []
networks:
  det: builtin:original/det
  bayes: builtin:original/bayes
differences: [[bayes, det]]
evaluate:
  protocols: [thesis]
  noises: {gaussian: thesis, fgsm: thesis}
  modes: [greedy, override]
  seeds: [0, 1, 2]
  epochs: 200
  epoch_steps: 1500
  robots: 16
  baselines: [random, forward, frontier]
