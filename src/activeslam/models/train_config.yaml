threads: 1
tensorboard: false
network:
  batch_norm: running
a2c:
  optimizer: adam
  adam_lr: 0.0003
  normalize_advantages: true
  rollout_graph: false
  objective: split   # Bayes only; the DET agent ignores it
