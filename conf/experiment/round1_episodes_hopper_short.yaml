# @package _global_
# Round 1, what fitted in the sitting: experiment 2 on Hopper at 1 M steps per episode of
# the evaluation, seeds 0 and 1, IV off.
#   python -m mjvar.train -m +experiment=round1_episodes_hopper_short
defaults:
  - round1_episodes_hopper
  - _self_
es:
  max_steps: 1000000
hydra:
  sweep:
    dir: outputs/experiments/episodes_short
  sweeper:
    params:
      es.seed: 0,1
