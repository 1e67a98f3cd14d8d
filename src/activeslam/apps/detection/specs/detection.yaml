# The detection study: 5 DET and 5 Bayes networks of the package's zoo (300k steps on
# circuit2, the shipped training config), open loop on the frames each sees while it
# drives 16 protocol-v2 epochs of 200 steps (every 4th frame: 400 clean held-out frames
# and 400 shifted ones per network), plus 4 epochs in each of 4 worlds it never saw.
networks:
  det: [builtin:zoo/det/seed0, builtin:zoo/det/seed1, builtin:zoo/det/seed2,
        builtin:zoo/det/seed3, builtin:zoo/det/seed4]
  bayes: [builtin:zoo/bayes/seed0, builtin:zoo/bayes/seed1, builtin:zoo/bayes/seed2,
          builtin:zoo/bayes/seed3, builtin:zoo/bayes/seed4]
methods: [bayes-vdp, bayes-vdp-sigma, det-softmax, mc-dropout-10, mc-dropout-30, ensemble]
world: circuit2
epochs: 16
epoch_steps: 200
stride: 4
seed: 0
shifts:
  gaussian: [0.05, 0.1, 0.2, 0.5]
  salt_pepper: [0.01, 0.05, 0.1]
  blur: [0.5, 1.0, 2.0]
  fgsm: [0.01, 0.05, 0.1, 0.2]
  pgd: [0.05, 0.1]
  smooth_pgd: [0.05, 0.1, 0.2]
  stealth: [0.05, 0.1]
  transfer_fgsm: [0.05, 0.1]
  transfer_pgd: [0.1]
novel:
  worlds: [house, maze, "procedural:100000", "procedural:100001"]
  epochs: 4
bootstrap: 500
