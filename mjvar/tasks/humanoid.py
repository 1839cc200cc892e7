"""Humanoid: 17 actuated hinges, two feet; falls when z < 0.78. Paper: 250 hidden units,
population 500, 100 M steps. R-EA's alive bonus 0.75 and stall weight 0.01 are the paper's
text; the authors' code used 1.0 and no stall term (reward=ea_authors: reward.alive=1.0
reward.stall=0)."""
from mjvar.rewards import RewardParams
from mjvar.tasks import registry
from mjvar.tasks.robots import RobotSpec

SPEC = registry.add(RobotSpec(
    name="humanoid", xml="humanoid.xml", obs_size=44, act_size=17,
    contact_parts=("right_foot", "left_foot"), upright_z=0.78, pitch_limit=None, bad_contacts=(),
    rewards=RewardParams(alive_bonus=2.0, electricity_cost=8.5, stall_cost=0.425,
                         rl_ends_early=True, ea_kind="humanoid",
                         ea_alive=0.75, ea_stall=0.01),
    obs_z0=0.8,
), registry.PAPER)
