"""The two reward sets, as pure functions of batched arrays.

R-RL is PyBullet's locomotion reward (used by RL papers); R-EA is the reward of Pagliuca,
Milano & Nolfi (2020) that the paper uses for evolution. Every function takes arrays of
shape [B, ...] and returns [B]. These are the readable definitions; the control loop (the
dm_control tasks and the population evaluator, which therefore cannot drift apart) runs
the same formulas compiled in `mjvar/_kernel.c`, held to these by tests/test_kernel.py.
"""
from __future__ import annotations

import dataclasses
from typing import Dict

import numpy as np

REWARD_SETS = ("ea", "rl")
JOINT_LIMIT = 0.99  # |normalised position| above this counts as "at the limit"


@dataclasses.dataclass(frozen=True)
class RewardParams:
    """Per-robot constants of both reward sets (DESIGN's reward table)."""

    alive_bonus: float         # R-RL bonus when upright (the penalty when fallen is -1)
    electricity_cost: float    # R-RL weight of mean |a * 0.1 qdot|
    stall_cost: float          # R-RL weight of mean a^2
    rl_ends_early: bool        # R-RL ends the episode when fallen (HalfCheetah never does)
    ea_kind: str               # which R-EA formula: progress | halfcheetah | ant | humanoid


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
        return {"progress": progress, "alive": zeros + 0.01, "stall": -0.01 * stall(action),
                "joints_at_limit": -0.1 * joints_at_limit(joint_pos_norm)}
    if kind == "humanoid":
        return {"progress": progress, "alive": zeros + 0.75, "stall": -0.01 * stall(action),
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
