# @package _global_
# Round 2 (issue 17, part C): experiment 2 on Hopper with seeds 5-9, beside round 1's
# seeds 0-4 in the same sweep (ten seeds at 5 M steps per episode of the evaluation);
# 1, 3 and 5 episodes per evaluation, R-EA, IV off.
#   python -m mjvar.train -m +experiment=round2_ten_seeds_episodes [es.seed=N]
defaults:
  - round1_episodes_hopper
  - _self_
hydra:
  sweeper:
    params:
      es.seed: range(5,10)
