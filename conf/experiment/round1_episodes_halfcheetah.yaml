# @package _global_
# Round 1, experiment 2 on HalfCheetah: 1, 3 and 5 episodes per evaluation, R-EA, 5 M
# steps per episode of the evaluation, IV off, seeds 0-4.
#   python -m mjvar.train -m +experiment=round1_episodes_halfcheetah [es.seed=N]
defaults:
  - round1_episodes_hopper
  - _self_
hydra:
  sweeper:
    params:
      task: halfcheetah
