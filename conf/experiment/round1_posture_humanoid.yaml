# @package _global_
# Round 1, experiment 1 on the Humanoid with the paper's settings (250 hidden units, R-EA
# of the paper's text: alive 0.75, stall -0.01 mean(a^2)): posture 0.1 and 0.03, 10 M
# steps, IV off, seeds 0-4. The authors' settings: round2_humanoid_authors.
#   python -m mjvar.train -m +experiment=round1_posture_humanoid [es.seed=N]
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
      task: humanoid
      reward: ea
