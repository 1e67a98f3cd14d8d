# A small detection study for CI: one network per family, a few frames and levels.
networks:
  det: [builtin:det]
  bayes: [builtin:bayes]
methods: [bayes-vdp, det-softmax, mc-dropout-10]
epochs: 4
epoch_steps: 24
stride: 2
shifts:
  gaussian: [0.2]
  fgsm: [0.1]
  stealth: [0.1]
  transfer_fgsm: [0.1]
novel:
  worlds: [house]
  epochs: 2
bootstrap: 50
