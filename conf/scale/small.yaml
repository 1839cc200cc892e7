# @package _global_
# One machine's scale: 5 replications, each task's `small_steps` budget (5 M steps;
# Humanoid 10 M). The conditions are the paper's.
#   python -m mjvar.train -m +experiment=action_noise scale=small task=hopper
scale:
  name: small
es:
  max_steps: ${task.small_steps}
hydra:
  sweeper:
    params:
      es.seed: range(5)
