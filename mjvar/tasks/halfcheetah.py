"""HalfCheetah: planar quadruped-like runner, six hinges, six tracked parts.

Upright means |pitch| < 1 and neither thighs nor shins touch the floor. Under R-RL the
episode never ends early (the alive term just turns to -1); under R-EA it ends.
"""
from mjvar.rewards import RewardParams
from mjvar.tasks import registry
from mjvar.tasks.robots import RobotSpec

SPEC = registry.add(RobotSpec(
    name="halfcheetah", xml="halfcheetah.xml", obs_size=26, act_size=6,
    contact_parts=("ffoot", "fshin", "fthigh", "bfoot", "bshin", "bthigh"),
    upright_z=None, pitch_limit=1.0, bad_contacts=("fshin", "fthigh", "bshin", "bthigh"),
    rewards=RewardParams(alive_bonus=1.0, electricity_cost=2.0, stall_cost=0.1,
                         rl_ends_early=False, ea_kind="halfcheetah"),
), registry.PAPER, title="HalfCheetah")
