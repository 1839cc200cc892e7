# @package _global_
# Round 2 (issue 17, part C): experiment 3 on Hopper with seeds 5-9, beside round 1's
# seeds 0-4 in the same sweep (ten seeds at 5 M steps): the six action-noise conditions
# (posture 0.03), R-EA and R-RL, IV off.
#   python -m mjvar.train -m +experiment=round2_ten_seeds_action_noise [es.seed=N]
defaults:
  - action_noise
  - override /scale: small
  - _self_
iv:
  enabled: false
hydra:
  sweep:
    dir: outputs/experiments/action_noise_small
  sweeper:
    params:
      es.seed: range(5,10)
      task: hopper
