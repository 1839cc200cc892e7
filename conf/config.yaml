# mjvar.train: OpenAI-ES under morphological variations (Carvalho & Nolfi).
# Every key is documented in README.md ("Configuration").
defaults:
  - mjvar_train_schema   # the schema (mjvar/config.py): every key's type and rules
  - task: hopper
  - reward: ea
  - noise: default
  - _self_

es:
  # sigma, lr, weight_decay: mjvar.esconfig.ESConfig's defaults (tests/test_defaults.py holds them equal)
  pop_size: ${task.pop_size}   # even: pop_size/2 mirrored pairs
  sigma: 0.02
  lr: 0.01
  weight_decay: 0.005
  max_steps: ${task.max_steps} # budget of environment steps (multiplied by es.episodes)
  episodes: 1                  # episodes per evaluation (paper: 1, 2, 3, 5, 10)
  postevals: 3                 # post-evaluation episodes of each generation's best
  posteval_seeds: fixed        # fixed: seeded by seed + 100000 + generation (the authors' trainer); fresh: new draws
  seed: 0

iv:
  enabled: true         # re-evaluate the population under fresh variations every generation

parallel:
  workers: 0            # evaluation threads; 0 = all cores
  backend: local        # local | ray
  address: null         # ray: null starts a local Ray, "auto" joins a `ray start` cluster
  ray_tasks: 0          # ray: population chunks per generation; 0 = one per Ray CPU

log:
  checkpoint_every: 10  # generations between checkpoints (also written at the end)
  console: true         # one progress line per generation
  tensorboard: true
  video_every: 0        # generations between clips of best.npz in TensorBoard (videos/best; also at the end); 0 = off

resume: null            # path of a run directory to continue

hydra:
  callbacks:
    mjvar_sweep:        # a multirun prints its directory and resume command; Slurm jobs watched (mjvar/apps/cluster.py)
      _target_: mjvar.apps.cluster.SweepCallback
  run:
    dir: outputs/runs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}_${task.name}_${reward.name}   # microseconds: two runs started in one second get two directories
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
    subdir: ${hydra.job.num}_${task.name}_${reward.name}
  job:
    chdir: false
