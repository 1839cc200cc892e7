# @package _global_
# Round 2 (issue 17, part B): the paper's budget on claims 5, 6 and 8. Hopper, posture
# 0.03, fixed action noise 0.01 and 0.3, R-EA and R-RL, 50 M steps, IV off, seeds 0-4
# (20 runs, about 20 min per run per core here).
#   python -m mjvar.train -m +experiment=round2_budget [es.seed=N]
defaults:
  - action_noise
  - override /scale: small
  - _self_
es:
  max_steps: 50000000
iv:
  enabled: false
hydra:
  sweep:
    dir: outputs/experiments/action_noise_50m
  sweeper:
    params:
      task: hopper
      noise: a001,a03
