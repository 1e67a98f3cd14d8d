# Issue 18's acting-mode study: the zoo's 5 Bayes (split) networks, each acting greedy,
# override (Sigma[a_hat, a_hat] above the threshold calibrated on the clean level ->
# the lowest-variance action), thompson (logits drawn from N(mu, Sigma)) and risk-averse
# (argmax mu - k sigma, k = 1), clean and at two levels of each noise, through protocol v2.
# The mode - greedy differences are paired on the networks (modes.csv). `bayes-thesis`:
# the Bayes agent trained with the thesis objective's tuned config (specs/tuned/thesis.yaml),
# the study's networks of that method (the zoo's once exported); `bayes-code` the same with
# the code objective's (specs/tuned/code.yaml), and `bayes-thesis-inside` the thesis
# objective read with the KL inside the advantage weighting (specs/tuned/thesis-inside.yaml).
methods: [bayes, bayes-thesis, bayes-code, bayes-thesis-inside]
seeds: 0-4
variants:
  bayes-thesis: {agent: bayes, overrides: tuned/thesis.yaml}
  bayes-code: {agent: bayes, overrides: tuned/code.yaml}
  bayes-thesis-inside: {agent: bayes, overrides: tuned/thesis-inside.yaml}
train:
  steps: 300000
  world: circuit2
  config: shipped
evaluate:
  protocols: [v2]
  modes: [greedy, override, thompson, risk-averse]
  risk: 1.0
  noises: {gaussian: [0.1, 0.5], fgsm: [0.05, 0.2]}
  epochs: 8
  epoch_steps: 1500
  robots: 8
