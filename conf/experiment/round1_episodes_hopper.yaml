# @package _global_
# Round 1, experiment 2 on Hopper: 1, 3 and 5 episodes per evaluation (posture 0.1, action
# 0.01), R-EA, 5 M steps per episode of the evaluation, IV off, seeds 0-4.
#   python -m mjvar.train -m +experiment=round1_episodes_hopper [es.seed=N]
defaults:
  - episodes
  - override /scale: small
  - _self_
iv:
  enabled: false
hydra:
  sweep:
    dir: outputs/experiments/episodes_small
  sweeper:
    params:
      task: hopper
      es.episodes: 1,3,5
