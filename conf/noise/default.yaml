# the paper's default variations; every key can be overridden (noise.action=0.3)
init: 0.1             # initial-posture noise on actuated joints (rad); paper: 0.1, 0.03
init_dist: uniform    # uniform U(-v, v) (authors' code) | gaussian N(0, v^2) (paper's text)
action: 0.01          # action-noise std per step; start level of incremental schedules
schedule: fixed       # fixed | inc_episode | inc_generation
action_max: null      # final level of the incremental schedules (paper: 0.36, 0.55)
# schedule iv_target (README "Morphological variations"): each generation the amplitude of `scheduled`
# is multiplied by step_factor if the measured SNR is above snr_target, divided by it if below,
# clipped to [amplitude_min, amplitude_max]; it starts from that variation's key (e.g. action)
scheduled: action     # the adapted variation: init | action (mjvar.variations.VARIATIONS)
snr_target: 0.3       # the SNR it steers to, in (0, 1)
amplitude_min: 0.001  # bounds of the amplitude
amplitude_max: 1.0
step_factor: 1.05     # one generation's factor, > 1
