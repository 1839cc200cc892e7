# @package _global_
# Round 3 (issue 30, design 3): claims 5 and 8 at the paper's budget for R-EA. Hopper, R-EA,
# posture 0.03, fixed action noise 0.01 and 0.3, 50 M steps, IV off, seeds 5-9 (with round
# 2's seeds 0-4 in action_noise_50m, ten seeds per arm). Pre-registered in
# docs/reproduction/RULES.md ("Round 3 designs") before any of its runs was collected.
#   python -m mjvar.train -m +experiment=round3_claim8_50m [es.seed=N]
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
    dir: outputs/experiments/action_noise_50m_ea_seeds5_9
  sweeper:
    params:
      es.seed: range(5,10)
      task: hopper
      reward: ea
      noise: a001,a03
