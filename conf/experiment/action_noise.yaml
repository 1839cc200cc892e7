# @package _global_
# Paper experiment 3: action noise fixed 0.01 / 0.3 / 0.6, increasing within the episode to
# 0.36 / 0.55, increasing across generations to 0.55 (posture 0.03); Hopper, HalfCheetah,
# Ant; both reward sets; 10 replications:  python -m mjvar.train -m +experiment=action_noise
hydra:
  sweeper:
    params:
      task: hopper,halfcheetah,ant
      reward: ea,rl
      noise: a001,a03,a06,inc_ep036,inc_ep055,inc_gen055
      es.seed: range(10)
