"""Ant: quadruped on a free joint, eight hinges, four feet; falls when z < 0.26."""
from mjvar.rewards import RewardParams
from mjvar.tasks import registry
from mjvar.tasks.robots import RobotSpec

SPEC = registry.add(RobotSpec(
    name="ant", xml="ant.xml", obs_size=28, act_size=8,
    contact_parts=("front_left_foot", "front_right_foot", "left_back_foot", "right_back_foot"),
    upright_z=0.26, pitch_limit=None, bad_contacts=(),
    rewards=RewardParams(alive_bonus=1.0, electricity_cost=2.0, stall_cost=0.1,
                         rl_ends_early=True, ea_kind="ant",
                         ea_alive=0.01, ea_stall=0.01),
), registry.PAPER)
