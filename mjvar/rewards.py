"""The two reward sets, as pure functions of batched arrays.

R-RL is PyBullet's locomotion reward (used by RL papers); R-EA is the reward of Pagliuca,
Milano & Nolfi (2020) that the paper uses for evolution. Every function takes arrays of
shape [B, ...] and returns [B]. These are the readable definitions; the control loop (the
dm_control tasks and the population evaluator, which therefore cannot drift apart) runs
the same formulas compiled in `mjvar/_kernel.c`, held to these by tests/test_kernel.py.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Dict, Optional

import numpy as np

REWARD_SETS = ("ea", "rl")
EA_WEIGHTED = ("ant", "humanoid")   # the robots whose R-EA has an alive bonus and a stall cost
JOINT_LIMIT = 0.99  # |normalised position| above this counts as "at the limit"
# the largest alive bonus / stall weight `reward.alive` / `reward.stall` accept: five times
# the largest per-robot value of either reward set (R-RL's Humanoid alive bonus, 2.0)
WEIGHT_MAX = 10.0


@dataclasses.dataclass(frozen=True)
class RewardParams:
    """Per-robot constants of both reward sets (DESIGN's reward table)."""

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
    """Weighted per-step terms (their sum is the step's reward), each [B].

    `action` is the noisy, unclipped action (as the original computes its costs).
    """
    zeros = np.zeros_like(progress)
    if reward == "rl":
        return {
            "progress": progress,
            "alive": np.where(upright, params.alive_bonus, -1.0),
            "electricity": -params.electricity_cost * electricity(action, joint_speed),
            "stall": -params.stall_cost * stall(action),
            "joints_at_limit": -0.1 * joints_at_limit(joint_pos_norm),
        }
    kind = params.ea_kind
    if kind == "progress":
        return {"progress": progress}
    if kind == "halfcheetah":
        return {"progress": progress, "joints_at_limit": -0.1 * joints_at_limit(joint_pos_norm)}
    if kind == "ant":
        return {"progress": progress, "alive": zeros + params.ea_alive, "stall": -params.ea_stall * stall(action),
                "joints_at_limit": -0.1 * joints_at_limit(joint_pos_norm)}
    if kind == "humanoid":
        return {"progress": progress, "alive": zeros + params.ea_alive, "stall": -params.ea_stall * stall(action),
                "joints_at_limit": -0.1 * joints_at_limit(joint_pos_norm),
                "joint_excess": -10.0 * joint_excess(joint_pos_norm),
                "heading": -0.1 * np.square(angle_to_target)}
    raise ValueError(f"unknown R-EA kind {kind!r}")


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
