# The explorers' training config (models/explorer): the shipped train_config.yaml with the
# exploration reward (its default constants written out) and a world and random spawn
# drawn per episode from the `train` suite (activeslam.world.suite).
threads: 1
tensorboard: false
worlds: train
env:
  reward: {preset: exploration, new_area_scale: 1.0, d_opt_scale: 1.0, d_opt_floor: 1.0e-4,
           crash_penalty: -5.0, loop_bonus: 0.0}
network:
  batch_norm: running
a2c:
  optimizer: adam
  adam_lr: 0.0003
  normalize_advantages: true
  rollout_graph: false
  objective: split   # Bayes only; the DET agent ignores it
