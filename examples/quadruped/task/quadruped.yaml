# A robot of your own (mjvar.tasks.user; docs/tutorials/own-robot.md): the quadruped with
# knees of quadruped.xml, beside this file. Train it with
#   python -m mjvar.train --config-dir examples/quadruped task=quadruped
name: quadruped
hidden: 32              # the controller's hidden units
pop_size: 40            # es.pop_size's default (even: mirrored pairs)
max_steps: 20000000     # es.max_steps's default
small_steps: 2000000    # scale=small's budget
robot:
  mjcf: quadruped.xml   # relative to this file
  contact_parts: [fl_foot, fr_foot, bl_foot, br_foot]
  upright_z: 0.25       # fallen when the torso is lower (it stands at 0.53)
  pitch_limit: null
  bad_contacts: []
  obs_size: 36          # 8 + 2 x 12 joints + 4 contacts: checked against the model
  act_size: 12
  rewards:              # R-EA's Ant formula (progress, alive bonus, stall cost); R-RL's weights
    ea_kind: ant
    ea_alive: 0.01
    ea_stall: 0.01
    alive_bonus: 1.0
    electricity_cost: 2.0
    stall_cost: 0.1
    rl_ends_early: true
