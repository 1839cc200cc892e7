# @package _global_
# Paper experiment 2: episodes per evaluation 1, 2, 3, 5, 10 (posture 0.1, action 0.01),
# R-EA; the step budget is multiplied by the episodes.
#   python -m mjvar.train -m +experiment=episodes               # scale=full: 10 seeds, 50 M steps
#   python -m mjvar.train -m +experiment=episodes scale=small   # 5 seeds, 5 M steps
# Re-running the same command resumes the sweep (finished runs skipped).
defaults:
  - /scale: full
  - _self_
hydra:
  sweep:
    dir: outputs/experiments/episodes_${scale.name}
    subdir: ${task.name}_${reward.name}_episodes${es.episodes}_seed${es.seed}
  sweeper:
    params:
      task: hopper,walker2d,halfcheetah,ant,humanoid
      reward: ea
      es.episodes: 1,2,3,5,10
