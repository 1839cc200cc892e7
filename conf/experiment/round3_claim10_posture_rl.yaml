# @package _global_
# Round 3 (issue 30, design claim10_matched_rl): claim 10 at matched IV, R-RL. Hopper,
# uniform posture noise 0.33 rad (the amplitude at which posture noise's IV equals fixed
# action 0.3's, from docs/reproduction/matching_claim10/), action 0.01 fixed, 5 M steps,
# IV on, seeds 0-9. Pre-registered in docs/reproduction/RULES.md before any of its runs.
#   python -m mjvar.train -m +experiment=round3_claim10_posture_rl [es.seed=N]
defaults:
  - posture
  - override /scale: small
  - _self_
iv:
  enabled: true
hydra:
  sweep:
    dir: outputs/experiments/posture_matched_small
  sweeper:
    params:
      es.seed: range(0,10)
      task: hopper
      reward: rl
      noise.init: 0.33
