"""The five locomotion robots as ordinary dm_control environments.

    from mjvar.tasks import load
    env = load("hopper", reward="ea", init_noise=0.1, action_noise=0.01)
    ts = env.reset()            # ts.observation["observations"]: the 15-value observation
    ts = env.step(action)       # env.task.reward_terms: the weighted reward terms
"""
from __future__ import annotations

from typing import Optional

from mjvar.tasks import ant, halfcheetah, hopper, humanoid, walker2d
from mjvar.tasks.base import LocomotionTask, RobotPhysics, make_environment, make_physics
from mjvar.tasks.robots import RobotLayout, RobotSpec, observation_names
from mjvar.variations import KEYWORDS, NoiseConfig

SPECS = {m.SPEC.name: m.SPEC for m in (hopper, walker2d, halfcheetah, ant, humanoid)}
ROBOTS = tuple(SPECS)


def get_spec(name: str) -> RobotSpec:
    if name not in SPECS:
        raise ValueError(f"unknown robot {name!r}; allowed: {', '.join(ROBOTS)}")
    return SPECS[name]


def load(name: str, reward: str = "ea", noise: Optional[NoiseConfig] = None, *, seed=None,
         flat_observation: bool = True, reward_alive: Optional[float] = None,
         reward_stall: Optional[float] = None, **noise_keywords):
    """A dm_control `Environment` of robot `name` with 1000-step episodes.

    reward: "ea" (Pagliuca et al. 2020, the paper's evolution reward) or "rl" (PyBullet's).
    noise: the variations, a :class:`NoiseConfig` (default: `NoiseConfig()`, the paper's
    defaults); or, instead, its keywords `init_noise` / `init_dist` (initial-posture noise
    on the actuated joints, uniform or gaussian) and `action_noise` / `schedule` /
    `action_max` (per-step Gaussian action noise and its schedule: fixed, inc_episode,
    inc_generation, iv_target — here the fixed one: only the trainer adapts it; the
    incremental ones need action_max; for inc_generation set `env.task.progress`), and
    the body and surface variations `friction` / `mass` / `strength` / `length` /
    `body_dist` / `body_scope` / `scheduled` (mjvar.tasks.bodies),
    errors naming those keywords.
    seed: seeds the task's generator, from which every episode draws its episode seed.
    reward_alive / reward_stall: the reward set's alive bonus per step (R-RL: when upright)
    and weight of mean(a^2), as training's reward.alive / reward.stall; None keeps the
    robot's own (R-EA has them on ant and humanoid only, R-RL on every robot).
    """
    spec = get_spec(name)
    noise = noise_of(noise, noise_keywords)
    from mjvar import rewards as R
    R.check_reward_set(reward)
    weights = R.RewardWeights(alive=reward_alive, stall=reward_stall)
    R.weighted_params(name, spec.rewards, reward, weights, keys=("reward_alive", "reward_stall"))
    return make_environment(spec, reward, noise, seed=seed, flat_observation=flat_observation, weights=weights)


def noise_of(noise: Optional[NoiseConfig], keywords: dict) -> NoiseConfig:
    """`noise`, or the NoiseConfig of the noise keywords (not both)."""
    if noise is None:
        return NoiseConfig.from_keywords(**keywords)
    if not isinstance(noise, NoiseConfig):
        raise TypeError(f"noise={noise!r} is not allowed: it must be a NoiseConfig (or give its keywords "
                        f"{', '.join(KEYWORDS)})")
    if keywords:
        raise TypeError(f"noise= and {', '.join(sorted(keywords))} given together; give one of the two")
    return noise


__all__ = ["load", "get_spec", "SPECS", "ROBOTS", "LocomotionTask", "RobotPhysics", "RobotSpec",
           "RobotLayout", "NoiseConfig", "make_physics", "observation_names"]
