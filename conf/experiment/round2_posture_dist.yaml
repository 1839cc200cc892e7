# @package _global_
# Round 2 (issue 17, part D): the paper's wording of the posture noise, Gaussian
# N(0, 0.1^2), beside round 1's uniform U(-0.1, 0.1) (round1_posture_hopper's R-EA runs):
# Hopper, R-EA, action 0.01, 5 M steps, IV on (the SNR beside the paper's 25 %), seeds 0-4.
#   python -m mjvar.train -m +experiment=round2_posture_dist [es.seed=N]
defaults:
  - posture
  - override /scale: small
  - _self_
noise:
  init_dist: gaussian
hydra:
  sweep:
    dir: outputs/experiments/posture_gauss_small
  sweeper:
    params:
      task: hopper
      reward: ea
      noise.init: 0.1
