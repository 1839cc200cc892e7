# @package _global_
# Paper experiment 1: initial-posture noise 0.1 vs 0.03 (action noise 0.01), five tasks,
# both reward sets, 10 replications:  python -m mjvar.train -m +experiment=posture
hydra:
  sweeper:
    params:
      task: hopper,walker2d,halfcheetah,ant,humanoid
      reward: ea,rl
      noise.init: 0.1,0.03
      es.seed: range(10)
