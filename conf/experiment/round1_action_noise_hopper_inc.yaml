# @package _global_
# Round 1, experiment 3 on Hopper, the incremental schedules (within the episode to 0.36 /
# 0.55, across generations to 0.55), R-EA and R-RL, 5 M steps, seeds 0-4. IV off: no
# claim uses these schedules' IV (IV doubles a run's cost).
#   python -m mjvar.train -m +experiment=round1_action_noise_hopper_inc [es.seed=N]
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
      task: hopper
      noise: inc_ep036,inc_ep055,inc_gen055
