# @package _global_
# The paper's IV ordering: the Impact of Variations of the five robots under the default
# variations (posture 0.1, action 0.01), R-EA, IV measured every generation.
#   python -m mjvar.train -m +experiment=iv_order               # scale=full: 10 seeds, 50/100 M steps
#   python -m mjvar.train -m +experiment=iv_order scale=small   # 5 seeds, 5 M (Humanoid 10 M) steps
# Re-running the same command resumes the sweep (finished runs skipped).
defaults:
  - /scale: full
  - _self_
iv:
  enabled: true
hydra:
  sweep:
    dir: outputs/experiments/iv_order_${scale.name}
    subdir: ${task.name}_${reward.name}_seed${es.seed}
  sweeper:
    params:
      task: hopper,walker2d,halfcheetah,ant,humanoid
      reward: ea
      noise.init: "0.1"
