# @package _global_
# Round 1, experiment 1 on Hopper: posture noise 0.1 (uniform), action 0.01, R-EA and R-RL,
# 5 M steps, IV on, seeds 0-4. Posture 0.03 with action 0.01 is experiment 3's a001
# (round1_action_noise_hopper_fixed).
#   python -m mjvar.train -m +experiment=round1_posture_hopper [es.seed=N]
defaults:
  - posture
  - override /scale: small
  - _self_
hydra:
  sweep:
    dir: outputs/experiments/posture_small
  sweeper:
    params:
      task: hopper
      noise.init: 0.1
