# @package _global_
# Round 3 (issue 30, design 1): claim 6's mechanism at the paper's budget. Hopper, R-RL,
# posture 0.03, fixed action noise 0.01 and 0.3, 50 M steps, IV off, seeds 5-9 (with round
# 2's seeds 0-4 in action_noise_50m, ten seeds per arm). Pre-registered in
# docs/reproduction/RULES.md ("Round 3 designs") before any of its runs was collected.
#   python -m mjvar.train -m +experiment=round3_claim6_50m [es.seed=N]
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
    dir: outputs/experiments/action_noise_50m_rl_seeds5_9
  sweeper:
    params:
      es.seed: range(5,10)
      task: hopper
      reward: rl
      noise: a001,a03
