# experiment 3 condition: inc_ep036 (posture noise 0.03)
defaults:
  - default
  - _self_
init: 0.03
action: 0.01
schedule: inc_episode
action_max: 0.36
