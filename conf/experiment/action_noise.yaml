# @package _global_
# Paper experiment 3: action noise fixed 0.01 / 0.3 / 0.6, increasing within the episode to
# 0.36 / 0.55, increasing across generations to 0.55 (posture 0.03); Hopper, HalfCheetah,
# Ant; both reward sets.
#   python -m mjvar.train -m +experiment=action_noise               # scale=full: 10 seeds, 50 M steps
#   python -m mjvar.train -m +experiment=action_noise scale=small   # 5 seeds, 5 M steps
# Re-running the same command resumes the sweep: finished runs are skipped, unfinished ones
# continue from their checkpoints (the directory is fixed per experiment and scale).
defaults:
  - /scale: full
  - _self_
hydra:
  sweep:
    dir: outputs/experiments/action_noise_${scale.name}
    subdir: ${task.name}_${reward.name}_${hydra:runtime.choices.noise}_seed${es.seed}
  sweeper:
    params:
      task: hopper,halfcheetah,ant
      reward: ea,rl
      noise: a001,a03,a06,inc_ep036,inc_ep055,inc_gen055
