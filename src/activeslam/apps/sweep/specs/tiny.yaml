# A tiny sweep that runs end to end in a few minutes (CI runs it, kills it once and
# resumes it): 2 methods x 2 training seeds x 1024 training steps, 1 level x 2 epochs.
methods: [det, bayes]
seeds: 0-1
train:
  steps: 1024
  world: circuit2
  config: shipped
  overrides: {epoch_steps: 250}
  zoo: false
evaluate:
  protocols: [v2]
  noises: {gaussian: [0.3]}
  epochs: 2
  epoch_steps: 100
  robots: 2
