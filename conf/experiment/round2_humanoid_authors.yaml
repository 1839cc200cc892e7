# @package _global_
# Round 2 (issue 17, part D): the Humanoid with the authors' settings instead of the
# paper's text: 64 hidden units (paper: 250) and R-EA with alive bonus 1.0 and no stall
# term (paper: 0.75 and -0.01 mean(a^2); reward=ea_authors). Posture 0.03 and 0.1, action
# 0.01, 10 M steps, IV off, seeds 0-4: does it walk at 0.03 and not at 0.1?
#   python -m mjvar.train -m +experiment=round2_humanoid_authors [es.seed=N]
defaults:
  - posture
  - override /scale: small
  - override /task: humanoid
  - override /reward: ea_authors
  - _self_
task:
  hidden: 64
iv:
  enabled: false
hydra:
  sweep:
    dir: outputs/experiments/humanoid_authors_small
  sweeper:
    params:
      task: humanoid
      reward: ea_authors
