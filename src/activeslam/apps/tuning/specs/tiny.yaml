# A tiny search that runs end to end in a minute or two (CI runs it).
objectives: [thesis]
trials: 3
seed: 0
max_steps: 512
report_every: 256
grace_steps: 256
reduction_factor: 2
space:
  a2c.nll_weight: {loguniform: [0.1, 1.0]}
  a2c.normalize_advantages: {choice: [true, false]}
train:
  world: circuit2
  config: shipped
  overrides: {epoch_steps: 64, a2c: {n_envs: 4}}
evaluate:
  protocol: v2
  epochs: 2
  epoch_steps: 60
  robots: 2
