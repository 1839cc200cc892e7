# experiment 3 condition: a06 (posture noise 0.03)
defaults:
  - default
  - _self_
init: 0.03
action: 0.6
schedule: fixed
action_max: null
