# @package _global_
# Paper experiment 2: episodes per evaluation 1, 2, 3, 5, 10 (posture 0.1, action 0.01),
# R-EA, 10 replications:  python -m mjvar.train -m +experiment=episodes
hydra:
  sweeper:
    params:
      task: hopper,walker2d,halfcheetah,ant,humanoid
      reward: ea
      es.episodes: 1,2,3,5,10
      es.seed: range(10)
