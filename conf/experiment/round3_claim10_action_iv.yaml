# @package _global_
# Round 3 (issue 30, designs claim10_matched_ea and _rl): fixed action noise 0.3 (posture
# 0.03) with IV on for seeds 5-9, R-EA and R-RL, 5 M steps (with round 1's IV-on seeds 0-4
# in action_noise_small, ten seeds with IV). IV on and off evolve identically in mjvar now,
# so these are round 2's IV-off runs of action_noise_seeds5_9 again, with their IV measured.
# Pre-registered in docs/reproduction/RULES.md before any of its runs.
#   python -m mjvar.train -m +experiment=round3_claim10_action_iv [es.seed=N]
defaults:
  - action_noise
  - override /scale: small
  - _self_
iv:
  enabled: true
hydra:
  sweep:
    dir: outputs/experiments/action_noise_iv_seeds5_9
  sweeper:
    params:
      es.seed: range(5,10)
      task: hopper
      noise: a03
