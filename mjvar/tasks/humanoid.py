"""Humanoid: 17 actuated hinges, two feet; falls when z < 0.78. Paper: 250 hidden units,
population 500, 100 M steps."""
from mjvar.rewards import RewardParams
from mjvar.tasks.robots import RobotSpec

SPEC = RobotSpec(
    name="humanoid", xml="humanoid.xml", obs_size=44, act_size=17,
    contact_parts=("right_foot", "left_foot"), upright_z=0.78, pitch_limit=None, bad_contacts=(),
    rewards=RewardParams(alive_bonus=2.0, electricity_cost=8.5, stall_cost=0.425,
                         rl_ends_early=True, ea_kind="humanoid"),
    obs_z0=0.8,
    hidden=250, pop_size=500, max_steps=100_000_000,
)
