# @package _global_
# The paper's scale: 10 replications, each task's own budget (50 M steps; Humanoid 100 M).
# Chosen by the experiment presets:  python -m mjvar.train -m +experiment=posture scale=full
scale:
  name: full
hydra:
  sweeper:
    params:
      es.seed: range(10)
