# @package _global_
# Round 1, experiment 1 on HalfCheetah: posture noise 0.1 and 0.03, R-EA and R-RL, 5 M
# steps, seeds 0-4. IV off: no claim uses it (claim 1's ordering is iv_order's).
#   python -m mjvar.train -m +experiment=round1_posture_halfcheetah [es.seed=N]
defaults:
  - posture
  - override /scale: small
  - _self_
iv:
  enabled: false
hydra:
  sweep:
    dir: outputs/experiments/posture_small
  sweeper:
    params:
      task: halfcheetah
