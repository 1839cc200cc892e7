"""The robots as ordinary dm_control environments.

    from mjvar.tasks import load
    env = load("hopper", reward="ea", init_noise=0.1, action_noise=0.01)
    ts = env.reset()            # ts.observation["observations"]: the 15-value observation
    ts = env.step(action)       # env.task.reward_terms: the weighted reward terms
    env = load("examples/quadruped/task/quadruped.yaml")   # a robot of your own (mjvar.tasks.user)
    env = load("dmc:walker-walk")                           # a dm_control suite task (mjvar.tasks.dmc)

Every robot is in one registry (mjvar.tasks.registry): the paper's five register in their
modules, in the paper's order; ROBOTS is that list.
"""
from __future__ import annotations

import pathlib
from typing import Optional

# registered on import, in this order (the paper's)
from mjvar.tasks import hopper, walker2d, halfcheetah, ant, humanoid  # noqa: F401,I001
from mjvar.tasks import registry
from mjvar.tasks.robots import RobotLayout, RobotSpec, observation_names
from mjvar.variations import KEYWORDS, NoiseConfig

ROBOTS = registry.names(registry.PAPER)
SPECS = {name: registry.get(name) for name in ROBOTS}


def get_spec(name) -> RobotSpec:
    """The spec of a task: a registered name (ROBOTS, a user robot read before), a
    dm_control suite task `dmc:<domain>-<task>`, a user robot's task file (a path ending
    in .yaml: mjvar.tasks.user), or a RobotSpec (registered as it is)."""
    if isinstance(name, RobotSpec):
        from mjvar.tasks import user
        return user.register_spec(name)
    if not isinstance(name, (str, pathlib.PurePath)) and isinstance(getattr(name, "name", None), str) \
            and name.name.startswith(registry.DMC_PREFIX):   # a DmcSpec (a Ray actor's task)
        return registry.add(name, "dmc")
    if isinstance(name, (str, pathlib.PurePath)) and str(name).endswith((".yaml", ".yml")):
        from mjvar.tasks import user
        return user.load_task_file(name)
    return registry.get(name)


def load(name, reward: str = "ea", noise: Optional[NoiseConfig] = None, *, seed=None,
         flat_observation: bool = True, reward_alive: Optional[float] = None,
         reward_stall: Optional[float] = None, **noise_keywords):
    """A dm_control `Environment` of robot `name` with 1000-step episodes: a name, a task
    file or a spec (see `get_spec`).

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
    if type(flat_observation) is not bool:   # "no" would be truthy
        raise ValueError(f"flat_observation={flat_observation!r} is not allowed: it must be True or False")
    spec = get_spec(name)
    noise = noise_of(noise, noise_keywords)
    from mjvar import rewards as R
    R.check_reward_set(reward)
    weights = R.RewardWeights(alive=reward_alive, stall=reward_stall)
    if spec.name.startswith(registry.DMC_PREFIX):
        from mjvar.tasks import dmc
        return dmc.make_environment(spec, reward, noise, seed=seed, flat_observation=flat_observation,
                                    weights=weights)
    R.weighted_params(spec.name, spec.rewards, reward, weights, keys=("reward_alive", "reward_stall"))
    from mjvar.tasks.base import make_environment
    return make_environment(spec, reward, noise, seed=seed, flat_observation=flat_observation, weights=weights)


# the dm_control task's names, imported on first use: the registry and the specs need no
# dm_control (importing it chooses the OpenGL backend, and takes a second)
_BASE = ("LocomotionTask", "RobotPhysics", "make_environment", "make_physics")


def __getattr__(name):
    if name in _BASE:
        from mjvar.tasks import base
        return getattr(base, name)
    raise AttributeError(f"module 'mjvar.tasks' has no attribute {name!r}")


def check_noise(spec, noise: NoiseConfig) -> None:
    """ValueError where the task cannot have `noise`'s variations (a dm_control suite task
    has no body kinds: mjvar.tasks.dmc)."""
    if spec.name.startswith(registry.DMC_PREFIX):
        from mjvar.tasks import dmc
        dmc.check_noise(spec, noise)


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


__all__ = ["load", "get_spec", "registry", "SPECS", "ROBOTS", "LocomotionTask", "RobotPhysics", "RobotSpec",
           "RobotLayout", "NoiseConfig", "make_physics", "observation_names"]
