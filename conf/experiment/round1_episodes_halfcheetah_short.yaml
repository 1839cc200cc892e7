# @package _global_
# Round 1, the token scale of round1_episodes_hopper_short for HalfCheetah: 1 M steps per
# episode of the evaluation, seeds 0-4, IV off.
#   python -m mjvar.train -m +experiment=round1_episodes_halfcheetah_short
defaults:
  - round1_episodes_halfcheetah
  - _self_
es:
  max_steps: 1000000
hydra:
  sweep:
    dir: outputs/experiments/episodes_short
