"""The two reward sets, as pure functions of batched arrays.

R-RL is PyBullet's locomotion reward (used by RL papers); R-EA is the reward of Pagliuca,
Milano & Nolfi (2020) that the paper uses for evolution. Every function takes arrays of
shape [B, ...] and returns [B]. These are the readable definitions; the control loop (the
dm_control tasks and the population evaluator, which therefore cannot drift apart) runs
the same formulas compiled in `mjvar/kernel/kernel.c`, held to these by tests/test_kernel.py.

Each fact once: the numbers of the formulas live here (the kernel receives them in its
Robot struct and writes none of its own); which terms each formula has, and their order,
live in the kernel (`_native.reward_kinds()`, its REWARD_KINDS list), which
`reward_terms` follows.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Dict, Optional

import numpy as np

REWARD_SETS = ("ea", "rl")
SUITE_KIND = "suite"   # a dm_control suite task's RewardParams.ea_kind: its own reward, no formula of these
EA_WEIGHTED = ("ant", "humanoid")   # the robots whose R-EA has an alive bonus and a stall cost
JOINT_LIMIT = 0.99  # |normalised position| above this counts as "at the limit"
LIMIT_COST = 0.1       # weight of the number of joints at their limit (both reward sets)
FALLEN_PENALTY = 1.0   # R-RL's alive term when not upright is minus this
EXCESS_COST = 10.0     # R-EA Humanoid: weight of how far the joints are beyond their limits
HEADING_COST = 0.1     # R-EA Humanoid: weight of the squared angle to the target
# the largest alive bonus / stall weight `reward.alive` / `reward.stall` accept: five times
# the largest per-robot value of either reward set (R-RL's Humanoid alive bonus, 2.0)
WEIGHT_MAX = 10.0


@dataclasses.dataclass(frozen=True)
class RewardParams:
    """Per-robot constants of both reward sets (docs/guide/tasks.md, "Rewards")."""

    alive_bonus: float         # R-RL bonus when upright (the penalty when fallen is -1)
    electricity_cost: float    # R-RL weight of mean |a * 0.1 qdot|
    stall_cost: float          # R-RL weight of mean a^2
    rl_ends_early: bool        # R-RL ends the episode when fallen (HalfCheetah never does)
    ea_kind: str               # which R-EA formula: progress | halfcheetah | ant | humanoid
    ea_alive: Optional[float] = None   # R-EA's alive bonus per step (None: its formula has none)
    ea_stall: Optional[float] = None   # R-EA's weight of mean a^2 (None: its formula has none)


@dataclasses.dataclass(frozen=True)
class RewardWeights:
    """A run's choice of the alive bonus and the stall weight (config keys `reward.alive`,
    `reward.stall`). None keeps the robot's own value of the reward set (the paper's); a
    number replaces it: R-EA's alive bonus and stall weight (Ant, Humanoid), R-RL's bonus
    when upright and stall cost (every robot)."""

    alive: Optional[float] = None
    stall: Optional[float] = None

    @property
    def is_default(self) -> bool:
        return self.alive is None and self.stall is None


def check_weight(key: str, value) -> Optional[float]:
    """None, or a number in [0, WEIGHT_MAX] as a float; ValueError naming `key` otherwise."""
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not math.isfinite(value) or not 0.0 <= value <= WEIGHT_MAX:
        raise ValueError(f"{key}={value!r} is not allowed: it must be null (the robot's own value) or a "
                         f"finite number in [0, {WEIGHT_MAX:g}]")
    return float(value)


def weighted_params(robot: str, params: RewardParams, reward: str, weights: RewardWeights,
                    keys=("reward.alive", "reward.stall")) -> RewardParams:
    """`params` with `weights` applied for reward set `reward`: what the kernel and the
    numpy reference compute with. A weight is refused (ValueError naming its key, `keys`)
    where the reward set's formula for this robot has no such term: R-EA of Hopper,
    Walker2d and HalfCheetah has neither an alive bonus nor a stall cost."""
    check_reward_set(reward)
    alive, stall = (check_weight(k, v) for k, v in zip(keys, (weights.alive, weights.stall)))
    if params.ea_kind == SUITE_KIND:
        if reward != "ea" or alive is not None or stall is not None:
            raise ValueError(f"task={robot} has the dm_control suite's own reward: allowed reward=ea (the default, "
                             f"standing for it) without {keys[0]} or {keys[1]}")
        return params
    if reward == "rl":
        return dataclasses.replace(params, alive_bonus=params.alive_bonus if alive is None else alive,
                                   stall_cost=params.stall_cost if stall is None else stall)
    for key, term, value, own in zip(keys, ("alive", "stall"), (alive, stall), (params.ea_alive, params.ea_stall)):
        if value is not None and own is None:
            raise ValueError(f"{key}={value:g} is not allowed with task={robot} reward=ea: {robot}'s R-EA has "
                             f"no {term} term; allowed for reward=ea on {' and '.join(EA_WEIGHTED)} and for "
                             "reward=rl on every robot")
    return dataclasses.replace(params, ea_alive=params.ea_alive if alive is None else alive,
                               ea_stall=params.ea_stall if stall is None else stall)


def formula(reward: str, params: RewardParams) -> str:
    """The name of the formula a robot's reward set `reward` uses: "rl" (R-RL), or its
    R-EA kind (progress | halfcheetah | ant | humanoid): a name of the kernel's
    `reward_kinds()`."""
    return "rl" if reward == "rl" else params.ea_kind


def check_reward_set(reward: str) -> str:
    if reward not in REWARD_SETS:
        raise ValueError(f"reward={reward!r} is unknown; allowed: {', '.join(REWARD_SETS)} "
                         "(ea: Pagliuca et al. 2020, rl: PyBullet's default)")
    return reward


def progress(dist_prev: np.ndarray, dist: np.ndarray, dt: float) -> np.ndarray:
    """Potential difference: the approach speed towards the target (≈ forward m/s)."""
    return (dist_prev - dist) / dt


def electricity(action: np.ndarray, joint_speed: np.ndarray) -> np.ndarray:
    """Mean |a * 0.1 qdot| over joints (joint_speed is already 0.1 qdot)."""
    return np.abs(action * joint_speed).mean(axis=-1)


def stall(action: np.ndarray) -> np.ndarray:
    return np.square(action).mean(axis=-1)


def joints_at_limit(joint_pos_norm: np.ndarray) -> np.ndarray:
    return (np.abs(joint_pos_norm) > JOINT_LIMIT).sum(axis=-1).astype(np.float64)


def joint_excess(joint_pos_norm: np.ndarray) -> np.ndarray:
    """Sum over joints of how far the normalised position is beyond ±1."""
    return np.maximum(0.0, np.abs(joint_pos_norm) - 1.0).sum(axis=-1)


def reward_terms(reward: str, params: RewardParams, *, progress: np.ndarray, upright: np.ndarray,
                 action: np.ndarray, joint_speed: np.ndarray, joint_pos_norm: np.ndarray,
                 angle_to_target: np.ndarray) -> Dict[str, np.ndarray]:
    """Weighted per-step terms (their sum is the step's reward), each [B], in the order
    the kernel adds them: the terms of this robot's formula (`formula`) as the kernel's
    `reward_kinds()` lists them (loading the kernel).

    `action` is the noisy, unclipped action (as the original computes its costs).
    """
    from mjvar.kernel import native as _native
    kind = formula(reward, params)
    kinds = _native.reward_kinds()
    if kind not in kinds:
        raise ValueError(f"unknown reward formula {kind!r}; the kernel has {', '.join(kinds)}")
    rl = reward == "rl"
    alive, stall_cost = (params.alive_bonus, params.stall_cost) if rl else (params.ea_alive, params.ea_stall)
    term = {
        "progress": lambda: progress,
        # R-RL's bonus holds while upright; R-EA's every step (its episode ends when fallen)
        "alive": lambda: np.where(upright, alive, -FALLEN_PENALTY) if rl else np.zeros_like(progress) + alive,
        "electricity": lambda: -params.electricity_cost * electricity(action, joint_speed),
        "stall": lambda: -stall_cost * stall(action),
        "joints_at_limit": lambda: -LIMIT_COST * joints_at_limit(joint_pos_norm),
        "joint_excess": lambda: -EXCESS_COST * joint_excess(joint_pos_norm),
        "heading": lambda: -HEADING_COST * np.square(angle_to_target),
    }
    return {name: term[name]() for name in kinds[kind][1]}


def total(terms: Dict[str, np.ndarray]) -> np.ndarray:
    """The step reward; terms are added in their (fixed) insertion order."""
    out = None
    for value in terms.values():
        out = value.copy() if out is None else out + value
    return out


def terminated(reward: str, params: RewardParams, upright: np.ndarray) -> np.ndarray:
    """Whether the episode ends here because the robot is no longer upright."""
    if reward == "rl" and not params.rl_ends_early:
        return np.zeros_like(upright, dtype=bool)
    return ~upright
