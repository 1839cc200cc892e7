# @package _global_
# Paper experiment 1: initial-posture noise 0.1 vs 0.03 (action noise 0.01), five tasks,
# both reward sets.
#   python -m mjvar.train -m +experiment=posture               # scale=full: 10 seeds, 50/100 M steps
#   python -m mjvar.train -m +experiment=posture scale=small   # 5 seeds, 5 M (Humanoid 10 M) steps
# Re-running the same command resumes the sweep (finished runs skipped).
defaults:
  - /scale: full
  - _self_
hydra:
  sweep:
    dir: outputs/experiments/posture_${scale.name}
    subdir: ${task.name}_${reward.name}_init${noise.init}_seed${es.seed}
  sweeper:
    params:
      task: hopper,walker2d,halfcheetah,ant,humanoid
      reward: ea,rl
      noise.init: 0.1,0.03
