# experiment 3 condition: a001 (posture noise 0.03)
defaults:
  - default
  - _self_
init: 0.03
action: 0.01
schedule: fixed
action_max: null
