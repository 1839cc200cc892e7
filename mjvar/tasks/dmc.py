"""dm_control suite tasks as mjvar tasks: `task=dmc:<domain>-<task>` (dmc:walker-walk).

The suite's own environment (its physics, observation, reward, termination and time limit)
with mjvar's variations added the way the locomotion task adds them: every episode draws
one episode seed (or takes `next_episode_seed`), from which come the suite task's own
random initial state (its `random` is seeded with it), the posture noise on the actuated
joints (added after the suite's initialisation, then forwarded) and the action noise of
every step (added to the controller's action, then clipped to the action bounds). The
observation is the suite's, flattened in its spec's order. The reward is the suite's
(`reward=ea`, the default, stands for it; R-RL and the reward weights are mjvar's
locomotion rewards and are refused here). The body and surface variations (friction,
mass, strength, length) change the suite model as they change a kernel robot's
(mjvar.tasks.bodies, from the suite's own MJCF); a kind the model has no parts of is refused.

These tasks have no compiled kernel: the trainer evaluates them through the generic path
(mjvar.evaluation.generic: the environment's own step in Python, over a thread pool).

The suite's task list is read from its source (`suite_tasks()`: the `@SUITE.add` functions
of the domains `dm_control.suite` imports), so naming the tasks costs no import of
dm_control (2 s, and it would choose the OpenGL backend); tests/test_dmc.py holds it
equal to `dm_control.suite.ALL_TASKS`.
"""
from __future__ import annotations

import collections
import contextlib
import dataclasses
import functools
import importlib.util
import pathlib
import re
from typing import Optional, Tuple

import numpy as np

from mjvar.rewards import SUITE_KIND, RewardParams
from mjvar.tasks import bodies
from mjvar.variations import BODY_KINDS, SEED_HIGH, NoiseConfig, action_noise, draw_episode_noise, init_noise

PREFIX = "dmc:"   # task=dmc:<domain>-<task> (mjvar.tasks.registry names them so)
# what a dm_control task's `task` section defaults to (es.pop_size's and es.max_steps'
# defaults; conf/task/<robot>.yaml holds the paper robots')
SETTINGS = dict(hidden=64, pop_size=40, max_steps=10_000_000, small_steps=1_000_000)
# stands for "the suite's own reward" where mjvar's config asks for reward parameters: no
# weight of R-EA's applies (reward.alive / reward.stall are refused)
SUITE_REWARD = RewardParams(alive_bonus=0.0, electricity_cost=0.0, stall_cost=0.0, rl_ends_early=False,
                            ea_kind=SUITE_KIND)


@dataclasses.dataclass(frozen=True)
class DmcSpec:
    """A dm_control suite task: what the controller and the trainer need of it."""
    name: str          # dmc:<domain>-<task>
    domain: str
    task: str
    obs_size: int
    act_size: int
    control_dt: float  # seconds of simulated time per control step (the suite's, e.g. walker's 0.025)
    rewards: RewardParams = SUITE_REWARD

    @property
    def xml_path(self) -> pathlib.Path:
        return _suite_folder() / f"{self.domain}.xml"


def _suite_folder() -> pathlib.Path:
    return pathlib.Path(importlib.util.find_spec("dm_control").submodule_search_locations[0]) / "suite"


@functools.lru_cache(maxsize=1)
def suite_tasks() -> Tuple[Tuple[str, str], ...]:
    """(domain, task) of every suite task, sorted by domain as `suite.ALL_TASKS`."""
    folder = _suite_folder()
    domains = re.findall(r"^from dm_control\.suite import (\w+)$", (folder / "__init__.py").read_text(), re.M)
    out = []
    for domain in sorted(domains):
        text = (folder / f"{domain}.py").read_text()
        if "SUITE = " not in text:
            continue
        out += [(domain, t) for t in re.findall(r"^@SUITE\.add\([^)]*\)\s*\ndef (\w+)\(", text, re.M)]
    return tuple(out)


def names() -> Tuple[str, ...]:
    return tuple(f"{PREFIX}{d}-{t}" for d, t in suite_tasks())


def parse(name: str) -> Tuple[str, str]:
    """(domain, task) of `dmc:<domain>-<task>`; ValueError naming the allowed ones."""
    body = name[len(PREFIX):] if name.startswith(PREFIX) else name
    domain, _, task = body.partition("-")
    if (domain, task) not in suite_tasks():
        domains = sorted({d for d, _ in suite_tasks()})
        near = [f"{PREFIX}{d}-{t}" for d, t in suite_tasks() if d == domain]
        raise ValueError(f"task={name!r} is not a dm_control suite task; allowed: "
                         + (", ".join(near) if near else f"dmc:<domain>-<task> with a domain of {', '.join(domains)}"))
    return domain, task


def _suite_env(domain: str, task: str, random=None):
    from dm_control import suite
    return suite.load(domain, task, task_kwargs={"random": random})


def spec_of(name: str) -> DmcSpec:
    """The spec of suite task `name` (its environment built once, for its sizes)."""
    domain, task = parse(name)
    env = _suite_env(domain, task, 0)
    obs = sum(int(np.prod(s.shape)) for s in env.observation_spec().values())
    act = int(np.prod(env.action_spec().shape))
    dt = float(env.control_timestep())
    env.close()
    return DmcSpec(name=name, domain=domain, task=task, obs_size=obs, act_size=act, control_dt=dt)


PARTS = {"friction": "robot geoms", "mass": "bodies", "strength": "actuators", "length": "limbs"}


def check_noise(spec: DmcSpec, noise: NoiseConfig) -> None:
    """ValueError for a body kind the suite task's model does not allow (one with nothing
    to vary: no parts of that kind)."""
    if not noise.body:
        return
    counts = bodies.of_robot(spec.xml_path).counts
    for kind in BODY_KINDS:
        if noise.body_amplitude(kind, 1.0) > 0 and not counts.get(kind):
            raise ValueError(f"task={spec.name}: noise.{kind} varies nothing on this model (it has no {PARTS[kind]}); "
                             f"allowed here: {', '.join(k for k in BODY_KINDS if counts.get(k)) or 'no body kind'}")


def check_reward(spec: DmcSpec, reward: str, weights=None) -> None:
    from mjvar import rewards as R
    R.weighted_params(spec.name, spec.rewards, reward, weights or R.RewardWeights())


def actuated_joints(model):
    """qpos addresses of the hinge and slide joints the actuators drive (the posture noise's)."""
    import mujoco
    out = []
    for a in range(model.nu):
        if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT:
            j = model.actuator_trnid[a, 0]
            if model.jnt_type[j] in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
                out.append(int(model.jnt_qposadr[j]))
    return np.array(out, dtype=int)


def make_environment(spec: DmcSpec, reward: str, noise: NoiseConfig, seed=None, flat_observation: bool = True,
                     weights=None):
    """The suite's environment of `spec` under mjvar's posture and action noise."""
    check_reward(spec, reward, weights)
    check_noise(spec, noise)
    env = _suite_env(spec.domain, spec.task)
    # the suite's Environment (its time limit, substeps, legacy step) around the wrapped task
    env._task = _make_task_class()(spec, env.task, noise, random=seed, flat_observation=flat_observation)
    return env


@functools.lru_cache(maxsize=1)
def _make_task_class():
    """The wrapper Task (defined on first use: dm_control's base.Task is imported then)."""
    from dm_control.suite import base
    from dm_env import specs

    class SuiteTask(base.Task):
        """A suite task under mjvar's episode seeds, posture noise and action noise."""

        def __init__(self, spec, inner, noise, random=None, flat_observation=True):
            super().__init__(random=random)
            self.spec, self.inner, self.noise, self.flat_observation = spec, inner, noise, flat_observation
            self.progress = 0.0
            self.next_episode_seed: Optional[int] = None
            self.episode_seed: Optional[int] = None
            self.step_count = 0
            self._joints = None
            self._body_changed: tuple = ()   # the model arrays the last episode's body variations changed

        def initialize_episode(self, physics):
            if self.next_episode_seed is not None:
                self.episode_seed, self.next_episode_seed = int(self.next_episode_seed), None
            else:
                self.episode_seed = int(self.random.randint(0, SEED_HIGH))
            check_noise(self.spec, self.noise)
            # the body and surface variations: only when on, or to undo an earlier episode's
            variation = bodies.of_robot(self.spec.xml_path) if self.noise.body or self._body_changed else None
            self._noise = draw_episode_noise([self.episode_seed], self.spec.act_size, self.noise.init_dist,
                                             body=variation and variation.plan(self.noise))
            if variation is not None:
                self._body_changed = variation.vary(physics.model.ptr, physics.data.ptr, self.noise,
                                                    self._noise.body_units[0], self.progress, self._body_changed)
            self.inner._random = np.random.RandomState(self.episode_seed)   # the suite's own draws
            self.inner.initialize_episode(physics)
            if self._joints is None:
                self._joints = actuated_joints(physics.model.ptr)
            if self.noise.init and len(self._joints):
                physics.data.qpos[self._joints] += init_noise(self.noise, self._noise.init_unit[0][:len(self._joints)])
                physics.forward()
            self.step_count = 0

        def before_step(self, action, physics):
            action = np.asarray(action, dtype=np.float64)
            if action.shape != (self.spec.act_size,):
                raise ValueError(f"{self.spec.name}: action has shape {action.shape}, expected ({self.spec.act_size},)")
            t = min(self.step_count, self._noise.action_unit.shape[1] - 1)
            noisy = action + action_noise(self.noise, self._noise.action_unit[:, t], t, self.progress)[0]
            spec = self.inner.action_spec(physics)
            self.inner.before_step(np.clip(noisy, spec.minimum, spec.maximum), physics)

        def after_step(self, physics):
            self.inner.after_step(physics)
            self.step_count += 1

        def action_spec(self, physics):
            return self.inner.action_spec(physics)

        def observation_spec(self, physics):
            if self.flat_observation:
                return collections.OrderedDict(
                    observations=specs.Array((self.spec.obs_size,), np.float64, name="observations"))
            return self.inner.observation_spec(physics)   # the suite's (NotImplementedError: from an observation)

        def get_observation(self, physics):
            obs = self.inner.get_observation(physics)
            if not self.flat_observation:
                return obs
            flat = np.concatenate([np.asarray(v, dtype=np.float64).ravel() for v in obs.values()])
            return collections.OrderedDict(observations=flat)

        def get_reward(self, physics):
            return self.inner.get_reward(physics)

        def get_termination(self, physics):
            return self.inner.get_termination(physics)

        def get_discount(self, physics):
            return self.inner.get_discount(physics)

    return SuiteTask


@contextlib.contextmanager
def hydra_options():
    """While mjvar.train's config is composed: every suite task an option of the `task`
    group in Hydra's ConfigStore, so that `task=dmc:walker-walk` chooses one as `task=hopper`
    chooses conf/task/hopper.yaml (and sweeps over them). Only then: the ConfigStore is
    every Hydra app's, and the other apps' `task=` is a plain key (python -m mjvar.bench
    task=hopper), which a `task` group there would turn into a group override."""
    from hydra.core.config_store import ConfigStore
    store = ConfigStore.instance()
    if "task" in store.repo:   # already, by an enclosing composition
        yield
        return
    for n in names():
        store.store(group="task", name=n, node={"name": n, **SETTINGS})
    try:
        yield
    finally:
        store.repo.pop("task", None)
