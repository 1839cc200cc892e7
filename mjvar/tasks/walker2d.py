"""Walker2d: planar biped, six actuated hinges, two feet; falls when z < 0.8 or |pitch| > 1."""
from mjvar.rewards import RewardParams
from mjvar.tasks import registry
from mjvar.tasks.robots import RobotSpec

SPEC = registry.add(RobotSpec(
    name="walker2d", xml="walker2d.xml", obs_size=22, act_size=6,
    contact_parts=("foot", "foot_left"), upright_z=0.8, pitch_limit=1.0, bad_contacts=(),
    rewards=RewardParams(alive_bonus=1.0, electricity_cost=2.0, stall_cost=0.1,
                         rl_ends_early=True, ea_kind="progress"),
), registry.PAPER)
