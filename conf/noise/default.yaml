# the paper's default variations; every key can be overridden (noise.action=0.3)
init: 0.1             # initial-posture noise on actuated joints (rad); paper: 0.1, 0.03
init_dist: uniform    # uniform U(-v, v) (authors' code) | gaussian N(0, v^2) (paper's text)
action: 0.01          # action-noise std per step; start level of incremental schedules
schedule: fixed       # fixed | inc_episode | inc_generation
action_max: null      # final level of the incremental schedules (paper: 0.36, 0.55)
