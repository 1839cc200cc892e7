# @package _global_
# Round 2 (issue 17, part C): experiment 3 on Hopper with seeds 5-9 (with round 1's seeds
# 0-4 in action_noise_small, ten seeds at 5 M steps): the six action-noise conditions
# (posture 0.03), R-EA and R-RL, IV off, in a directory of their own (the committed seeds
# 0-4 stay as they are; the runs are named as there).
#   python -m mjvar.train -m +experiment=round2_ten_seeds_action_noise [es.seed=N]
defaults:
  - action_noise
  - override /scale: small
  - _self_
iv:
  enabled: false
hydra:
  sweep:
    dir: outputs/experiments/action_noise_seeds5_9
  sweeper:
    params:
      es.seed: range(5,10)
      task: hopper
