# @package _global_
# Round 1 (REPRODUCTION.md), claim 1's token run: the IV ordering of the five robots at
# 1 M steps, 3 seeds (iv_order's conditions: posture 0.1, action 0.01, R-EA, IV on).
#   python -m mjvar.train -m +experiment=round1_iv_order_short
defaults:
  - iv_order
  - override /scale: small
  - _self_
es:
  max_steps: 1000000
hydra:
  sweep:
    dir: outputs/experiments/iv_order_short
  sweeper:
    params:
      es.seed: 0,1,2
