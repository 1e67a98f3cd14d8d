# The robustness study with the trained network as the unit (protocol v2): 5 networks per
# method (the package's zoo: 300k steps on circuit2 with the shipped training config),
# plus the original shipped pair (models/original: DET seed 0, Bayes the best of seeds
# 0-2, shipped until the median networks replaced them), each through every thesis level
# of Gaussian noise and FGSM and the clean level, 16 robot-epochs of 1500 steps per level
# and network. `bayes-thesis` (issue 18) is the Bayes agent trained with the `thesis`
# objective's best configuration of `activeslam tune objectives` (specs/tuned/thesis.yaml):
# the shipped config plus those overrides; `bayes-code` the same with the `code` objective's
# (specs/tuned/code.yaml), and `bayes-thesis-inside` with the `thesis-inside` objective's
# (specs/tuned/thesis-inside.yaml; eq 3.3 with the KL inside the advantage weighting).
methods: [det, bayes, bayes-thesis, bayes-code, bayes-thesis-inside]
seeds: 0-4
variants:
  bayes-thesis: {agent: bayes, overrides: tuned/thesis.yaml}
  bayes-code: {agent: bayes, overrides: tuned/code.yaml}
  bayes-thesis-inside: {agent: bayes, overrides: tuned/thesis-inside.yaml}
networks:
  det-original: builtin:original/det
  bayes-original: builtin:original/bayes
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
