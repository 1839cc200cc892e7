# the paper's default variations; every key can be overridden (noise.action=0.3)
# every key here is mjvar.variations.NoiseConfig's default, key for key (tests/test_defaults.py)
init: 0.1             # initial-posture noise on actuated joints (rad); paper: 0.1, 0.03
init_dist: uniform    # uniform U(-v, v) (authors' code) | gaussian N(0, v^2) (paper's text)
action: 0.01          # action-noise std per step; start level of incremental schedules
schedule: fixed       # fixed | inc_episode | inc_generation | iv_target
action_max: null      # final level of the incremental schedules (paper: 0.36, 0.55)
# body and surface variations, per episode (README "Body and surface variations"): relative
# amplitudes a, each episode's factors 1 + a*u; 0 = off
friction: 0.0         # floor and parts' friction
mass: 0.0             # link masses with their inertias
strength: 0.0         # each actuator's gear
length: 0.0           # limb lengths (bodies, sites, masses and inertias follow)
body_dist: uniform    # uniform u ~ U(-1, 1) (a < 1) | gaussian u ~ N(0, 1) clipped to +-3 (a < 1/3)
body_scope: part      # part: one factor per geom / link / actuator / limb | global: one per kind
# what a schedule moves: inc_generation raises it to action_max (action or a body kind;
# inc_episode: action only); iv_target adapts it (any of mjvar.variations.VARIATIONS)
scheduled: action     # init | action | friction | mass | strength | length
# iv_target (README "Morphological variations"): each generation the amplitude of `scheduled`
# is multiplied by step_factor if the measured SNR is above snr_target, divided by it if below,
# clipped to [amplitude_min, amplitude_max]; it starts from that variation's key (e.g. action)
snr_target: 0.3       # the SNR it steers to, in (0, 1)
amplitude_min: 0.001  # bounds of the amplitude
amplitude_max: 1.0
step_factor: 1.05     # one generation's factor, > 1
