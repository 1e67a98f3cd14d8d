# The robustness study with the trained network as the unit (protocol v2): 5 networks per
# method (the package's zoo: 300k steps on circuit2 with the shipped training config),
# plus the shipped pair, each through every thesis level of Gaussian noise and FGSM and the
# clean level, 16 robot-epochs of 1500 steps per level and network.
methods: [det, bayes]
seeds: 0-4
networks:
  det-shipped: builtin:det
  bayes-shipped: builtin:bayes
train:
  steps: 300000
  world: circuit2
  config: shipped
evaluate:
  protocols: [v2]
  noises: {gaussian: thesis, fgsm: thesis}
  epochs: 16
  epoch_steps: 1500
  robots: 16
