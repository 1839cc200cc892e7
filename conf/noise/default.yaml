# the paper's default variations; every key can be overridden (noise.action=0.3)
init: 0.1             # initial-posture noise on actuated joints (rad); paper: 0.1, 0.03
init_dist: uniform    # uniform U(-v, v) (authors' code) | gaussian N(0, v^2) (paper's text)
action: 0.01          # action-noise std per step; start level of incremental schedules
schedule: fixed       # fixed | inc_episode | inc_generation
action_max: null      # final level of the incremental schedules (paper: 0.36, 0.55)
# body and surface variations, per episode (README "Body and surface variations"): relative
# amplitudes a, each episode's factors 1 + a*u; 0 = off
friction: 0.0         # floor and parts' friction
mass: 0.0             # link masses with their inertias
strength: 0.0         # each actuator's gear
length: 0.0           # limb lengths (bodies, sites, masses and inertias follow)
body_dist: uniform    # uniform u ~ U(-1, 1) (a < 1) | gaussian u ~ N(0, 1) clipped to +-3 (a < 1/3)
body_scope: part      # part: one factor per geom / link / actuator / limb | global: one per kind
scheduled: action     # what inc_generation raises to action_max: action | friction | mass | strength | length
