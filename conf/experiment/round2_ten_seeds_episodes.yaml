# @package _global_
# Round 2 (issue 17, part C): experiment 2 on Hopper with seeds 5-9 (with round 1's seeds
# 0-4 in episodes_small, ten seeds at 5 M steps per episode of the evaluation); 1, 3 and
# 5 episodes per evaluation, R-EA, IV off, in a directory of their own (as
# round2_ten_seeds_action_noise; the runs are named as in episodes_small).
#   python -m mjvar.train -m +experiment=round2_ten_seeds_episodes [es.seed=N]
defaults:
  - round1_episodes_hopper
  - _self_
hydra:
  sweep:
    dir: outputs/experiments/episodes_seeds5_9
  sweeper:
    params:
      es.seed: range(5,10)
