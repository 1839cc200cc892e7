"""The shared dm_control Task and Physics of the five locomotion robots."""
from __future__ import annotations

import collections
from typing import Optional

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.rl import control
from dm_control.suite import base
from dm_env import specs

from mjvar.kernel import native as _native
from mjvar import rewards as R
from mjvar.tasks import bodies, robots
from mjvar.variations import EPISODE_STEPS, SEED_HIGH, NoiseConfig, action_noise, draw_episode_noise


class RobotPhysics(dm_mujoco.Physics):
    """dm_control Physics with the robot's quantities by name (batch of one)."""

    layout: robots.RobotLayout

    # dm_control pickles (and so deep-copies) a Physics as its MjData alone, and copy()
    # rebuilds it from that: the layout goes along (the kernel's view is made anew)
    def __getstate__(self):
        return super().__getstate__(), self.layout

    def __setstate__(self, state):
        data, self.layout = state
        super().__setstate__(data)

    def copy(self, share_model=False):
        new = super().copy(share_model=share_model)
        new.layout = self.layout
        return new

    def quantities(self) -> robots.Quantities:
        d = self.data
        # copies: the quantities must not change under us when the physics steps on
        return robots.measure(self.layout, d.qpos[None].copy(), d.qvel[None].copy(),
                              d.sensordata[None].copy(), d.site_xpos[None].copy(),
                              d.xmat[None].copy())

    def kernel_sim(self) -> _native.Sim:
        """The compiled kernel's view of this Physics' MjData (made once per MjData)."""
        data = self.data.ptr
        cached = getattr(self, "_kernel_sim", None)
        if cached is None or cached[0] is not data:
            cached = self._kernel_sim = (data, _native.make_sim(data))
        return cached[1]

    def torso_height(self) -> float:
        return float(self.data.sensordata[self.layout.s_pos.start + 2])

    def joint_positions(self) -> np.ndarray:
        """Actuated joints' positions normalised to [-1, 1] between their limits."""
        return self.quantities().joint_pos[0]

    def contacts(self) -> np.ndarray:
        return self.quantities().contacts[0]


def make_physics(spec: robots.RobotSpec) -> RobotPhysics:
    physics = RobotPhysics.from_xml_path(str(spec.xml_path))
    physics.layout = robots.RobotLayout(spec, physics.model.ptr)
    return physics


class LocomotionTask(base.Task):
    """Walk towards (1000, 0) under morphological variations, with R-EA or R-RL.

    Every episode draws one integer episode seed from the task's generator (or takes
    `next_episode_seed` when set); all its variations come from that seed, exactly as in
    the population evaluator. `progress` (steps done / budget) drives `inc_generation`.
    After each step, `reward_terms` holds the weighted terms whose sum is the reward.
    `weights` (mjvar.rewards.RewardWeights, None: the robot's own) sets the reward set's
    alive bonus and stall weight.
    """

    def __init__(self, spec: robots.RobotSpec, reward: str, noise: NoiseConfig, random=None,
                 flat_observation: bool = True, weights: Optional[R.RewardWeights] = None):
        super().__init__(random=random)
        self.spec = spec
        self.reward = R.check_reward_set(reward)
        self.weights = weights or R.RewardWeights()
        R.weighted_params(spec.name, spec.rewards, self.reward, self.weights)   # refused here, not at reset
        self.noise = noise
        self.flat_observation = flat_observation
        self.progress = 0.0
        self.next_episode_seed: Optional[int] = None
        self.episode_seed: Optional[int] = None
        self.reward_terms: dict = {}
        self.step_count = 0
        self._body_changed: tuple = ()   # the model arrays the last episode's body variations changed

    # -- episode -------------------------------------------------------------------------
    def initialize_episode(self, physics: RobotPhysics):
        lay = physics.layout
        if self.next_episode_seed is not None:
            self.episode_seed, self.next_episode_seed = int(self.next_episode_seed), None
        else:
            self.episode_seed = int(self.random.randint(0, SEED_HIGH))
        # the body and surface variations: only when on, or to undo an earlier episode's
        variation = bodies.of_robot(self.spec.xml_path) if self.noise.body or self._body_changed else None
        self._noise = draw_episode_noise([self.episode_seed], self.spec.act_size, self.noise.init_dist,
                                         body=variation and variation.plan(self.noise))
        if variation is not None:
            self._vary_body(physics, variation, self._noise.body_units[0])
        physics.data.qpos[:] = lay.initial_qpos(self.noise, self._noise.init_unit[0])
        physics.data.qvel[:] = 0.0
        physics.forward()  # reset_context forwards again afterwards; mj_forward is idempotent
        self.step_count = 0
        # observations and rewards come from the compiled kernel, the very functions the
        # population evaluator runs (mjvar/kernel/kernel.c)
        self._robot = robots.make_robot(self.spec, lay, physics.model.ptr, self.reward, self.weights)
        self._obs = np.empty(self.spec.obs_size)
        self._z0, self._dist = _native.start(self._robot, physics.kernel_sim())
        self._terminated = False
        self._reward = 0.0
        self.reward_terms = {}

    def _vary_body(self, physics: RobotPhysics, variation: bodies.BodyVariation, units):
        """The episode's body and surface variations (mjvar.tasks.bodies), applied to the
        Physics' model as the evaluator applies them to its slot's; the nominal model back
        when an episode has none after one that had (`_body_changed`: what the last
        episode changed; it goes along when the task is copied with its Physics)."""
        self._body_changed = variation.vary(physics.model.ptr, physics.data.ptr, self.noise, units, self.progress,
                                            self._body_changed)

    def action_spec(self, physics):
        n = self.spec.act_size
        return specs.BoundedArray((n,), np.float64, -np.ones(n), np.ones(n), name="action")

    def observation_spec(self, physics):
        """Known before the first reset (dm_control would otherwise build it from an
        observation, which needs an episode)."""
        n = len(self.spec.contact_parts)
        if self.flat_observation:
            return collections.OrderedDict(
                observations=specs.Array((self.spec.obs_size,), np.float64, name="observations"))
        slices = robots.group_slices(self.spec.act_size, n)
        return collections.OrderedDict((k, specs.Array((sl.stop - sl.start,), np.float64, name=k))
                                       for k, sl in slices.items())

    def before_step(self, action, physics: RobotPhysics):
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (self.spec.act_size,):
            raise ValueError(f"{self.spec.name}: action has shape {action.shape}, "
                             f"expected ({self.spec.act_size},)")
        if not np.all(np.isfinite(action)):
            raise ValueError(f"{self.spec.name}: action contains NaN or inf: {action}")
        t = min(self.step_count, EPISODE_STEPS - 1)
        self._action = action[None] + action_noise(self.noise, self._noise.action_unit[:, t], t, self.progress)
        physics.set_control(np.clip(self._action[0], -1.0, 1.0))

    def after_step(self, physics: RobotPhysics):
        self._reward, self.reward_terms, self._dist, self._terminated = _native.reward(
            self._robot, physics.kernel_sim(), self._dist, self._action[0])
        self.step_count += 1
        speed = float(np.linalg.norm(physics.data.sensordata[physics.layout.s_linvel]))
        if not speed <= robots.RUNAWAY_SPEED:
            # what the evaluator counts as a divergence; dm_control's own word for one
            raise control.PhysicsError(f"runaway physics: the torso moves at {speed:.3g} m/s "
                                       f"(more than {robots.RUNAWAY_SPEED:g})")

    # -- outputs -------------------------------------------------------------------------
    def get_observation(self, physics):
        _native.observe(self._robot, physics.kernel_sim(), self._z0, self._obs)
        flat = self._obs.copy()
        if self.flat_observation:
            return collections.OrderedDict(observations=flat)
        slices = robots.group_slices(self.spec.act_size, len(self.spec.contact_parts))
        return collections.OrderedDict((k, flat[slices[k]].copy()) for k in robots.OBS_GROUPS)

    def get_reward(self, physics):
        return self._reward

    def get_termination(self, physics):
        if self._terminated:
            return 0.0
        return None


def make_environment(spec: robots.RobotSpec, reward: str, noise: NoiseConfig, seed=None,
                     flat_observation: bool = True,
                     weights: Optional[R.RewardWeights] = None) -> control.Environment:
    task = LocomotionTask(spec, reward, noise, random=seed, flat_observation=flat_observation, weights=weights)
    physics = make_physics(spec)
    control_dt = robots.N_SUBSTEPS * physics.timestep()
    # half a step short of 1000, so float rounding cannot add a 1001st step
    return control.Environment(physics, task, time_limit=(EPISODE_STEPS - 0.5) * control_dt,
                               n_sub_steps=robots.N_SUBSTEPS)
