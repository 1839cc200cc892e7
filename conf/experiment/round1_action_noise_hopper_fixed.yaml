# @package _global_
# Round 1, experiment 3 on Hopper, the fixed action-noise levels 0.01 / 0.3 / 0.6 (posture
# 0.03), R-EA and R-RL, 5 M steps, IV on, seeds 0-4.
#   python -m mjvar.train -m +experiment=round1_action_noise_hopper_fixed [es.seed=N]
defaults:
  - action_noise
  - override /scale: small
  - _self_
hydra:
  sweep:
    dir: outputs/experiments/action_noise_small
  sweeper:
    params:
      task: hopper
      noise: a001,a03,a06
