"""The five robots as Gymnasium environments (the optional `gym` extra: gymnasium>=1.0).

    import gymnasium, mjvar.gym        # importing mjvar.gym registers the ids
    env = gymnasium.make("mjvar/Hopper-v0", reward="rl", init_noise=0.1, action_noise=0.01)
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

Each environment wraps the dm_control task of `mjvar.tasks.load` (the same physics,
observation, reward, variations and termination; nothing is re-implemented here), so an
episode is the dm_control episode of the same episode seed step for step. Gymnasium 1.x
no longer loads the `gymnasium.envs` entry point that pyproject.toml declares (older
Gymnasium and Gym did), hence the import; `gymnasium.make("mjvar.gym:mjvar/Hopper-v0")`
imports it for you.

This module imports dm_control only when an environment is made (mjvar.tasks's registry
needs none), so registering (on import, or through the entry point) never fixes the
OpenGL backend. `robot=` also takes a robot of your own, its task file
(`LocomotionEnv(robot="DIR/task/NAME.yaml")`, mjvar.tasks.user).
"""
from __future__ import annotations

import numbers
from typing import Any, Optional

import gymnasium
import numpy as np
from gymnasium import spaces

from mjvar.rewards import check_reward_set
from mjvar.tasks import registry
from mjvar.variations import EPISODE_STEPS, KEYWORDS, SEED_HIGH, NoiseConfig

# the keywords' defaults are NoiseConfig's (one place: mjvar.variations)
_NOISE = NoiseConfig()

# Gymnasium id -> mjvar robot: the registry's paper robots by their Gymnasium titles
IDS = {f"mjvar/{registry.title(name)}-v0": name for name in registry.names(registry.PAPER)}
SEED_MAX = 2**32 - 1          # the task's generator (numpy RandomState) takes seeds up to this


def _seed(name: str, value, hi: int) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral) \
            or not 0 <= value <= hi:
        raise ValueError(f"{name}={value!r} is not allowed: it must be an integer in [0, {hi}]")
    return int(value)


class LocomotionEnv(gymnasium.Env):
    """One robot of mjvar under morphological variations, with the Gymnasium API.

    robot: hopper, walker2d, halfcheetah, ant or humanoid (the registered ids set it), or a
        robot of your own: its task file DIR/task/NAME.yaml (mjvar.tasks.load takes the same).
    reward: "ea" (the paper's evolution reward) or "rl" (PyBullet's, used for PPO).
    init_noise, init_dist, action_noise, schedule, action_max: the variations, as in
        `mjvar.tasks.load` (the task adds the action noise to every action it is given).
    friction, mass, strength, length, body_dist, body_scope, scheduled: the body and
        surface variations (training's noise.<same name>; 0 = off), drawn per episode.
    reward_alive, reward_stall: the reward set's alive bonus and stall weight, as in
        `mjvar.tasks.load` (training's reward.alive / reward.stall; None: the robot's own).
    render_mode: None or "rgb_array" (off-screen, the robots' "track" camera, as
        `mjvar.render`); width, height: the frame size in pixels.

    Observation: the task's flat observation vector (float64, in [-5, 5]). Action:
    [-1, 1]^n (float32 space; an action is used at the precision it is given, as float64).
    `terminated`: the task ended the episode (a fall, by the reward set's rule, or a
    physics divergence: then `info["diverged"]` says why, the reward is 0 and the
    observation is the last finite one); `truncated`: the 1000-step limit.
    `reset(seed=s)` reseeds the task's generator as `load(..., seed=s)` does, so the
    episodes after it are that environment's episodes in order; `reset(options=
    {"episode_seed": e})` replays episode e (the task's `next_episode_seed`). `info`
    holds the `episode_seed` and, after a step, the weighted `reward_terms`.
    """

    # an environment's own metadata adds render_fps (one frame per control step plays in
    # real time): the control step is the task's, known once mjvar.tasks is imported
    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self, robot: str, reward: str = "ea", init_noise: float = _NOISE.init,
                 init_dist: str = _NOISE.init_dist, action_noise: float = _NOISE.action,
                 schedule: str = _NOISE.schedule, action_max: Optional[float] = _NOISE.action_max,
                 render_mode: Optional[str] = None, width: int = 640, height: int = 480,
                 reward_alive: Optional[float] = None, reward_stall: Optional[float] = None,
                 friction: float = _NOISE.friction, mass: float = _NOISE.mass,
                 strength: float = _NOISE.strength, length: float = _NOISE.length,
                 body_dist: str = _NOISE.body_dist, body_scope: str = _NOISE.body_scope,
                 scheduled: str = _NOISE.scheduled, **unknown):
        if unknown:
            allowed = ("reward", *KEYWORDS, "reward_alive", "reward_stall", "render_mode", "width", "height")
            raise TypeError(f"unknown keyword {', '.join(map(repr, unknown))} for {robot!r}; "
                            f"allowed: {', '.join(allowed)}")
        check_reward_set(reward)
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode={render_mode!r} is not allowed; allowed: None, "
                             f"{', '.join(map(repr, self.metadata['render_modes']))}")
        # the same rules as training's, its errors named by these keywords
        noise = NoiseConfig.from_keywords(init_noise=init_noise, init_dist=init_dist, action_noise=action_noise,
                                          schedule=schedule, action_max=action_max, friction=friction,
                                          mass=mass, strength=strength, length=length, body_dist=body_dist,
                                          body_scope=body_scope, scheduled=scheduled)
        self.render_mode, self.width, self.height = render_mode, width, height
        if render_mode is not None:
            from mjvar.render import camera as render
            for name, v in (("width", width), ("height", height)):
                if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Integral) \
                        or not 2 <= v <= render.MAX_SIDE:
                    raise ValueError(f"{name}={v!r} is not allowed: it must be an integer in "
                                     f"[2, {render.MAX_SIDE}]")
            # chooses the OpenGL backend before mjvar.tasks imports dm_control (if it has
            # not been imported already: then its backend stays)
            self._gl = render.import_gl()
        from mjvar.tasks import get_spec, load
        from mjvar.tasks.robots import CONTROL_DT, OBS_CLIP
        self.metadata = {**LocomotionEnv.metadata, "render_fps": 1.0 / CONTROL_DT}
        self.robot_spec = get_spec(robot)
        self._env = load(robot, reward=reward, noise=noise, reward_alive=reward_alive, reward_stall=reward_stall)
        n_obs, n_act = self.robot_spec.obs_size, self.robot_spec.act_size
        self.observation_space = spaces.Box(-OBS_CLIP, OBS_CLIP, (n_obs,), np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (n_act,), np.float32)
        self._obs = None
        self._camera = None
        self._needs_reset = True

    @property
    def task(self):
        """The dm_control task (episode_seed, reward_terms, progress for inc_generation)."""
        return self._env.task

    @property
    def dm_env(self):
        """The wrapped dm_control Environment."""
        return self._env

    _closed = False   # close() freed the physics (it had rendered): nothing of it can be used

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("this environment was closed (its physics freed); make a new one, or copy it "
                               "before close()")

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        self._check_open()
        if seed is not None:
            seed = _seed("seed", seed, SEED_MAX)
        super().reset(seed=seed)
        if seed is not None:
            self.task.random.seed(seed)
        options = dict(options or {})
        if "episode_seed" in options:
            self.task.next_episode_seed = _seed("episode_seed", options.pop("episode_seed"),
                                                SEED_HIGH)
        if options:
            raise ValueError(f"unknown reset option {', '.join(map(repr, options))}; "
                             "allowed: 'episode_seed'")
        ts = self._env.reset()
        self._obs = ts.observation["observations"]
        self._needs_reset = False
        return self._obs.copy(), {"episode_seed": self.task.episode_seed}

    def step(self, action):
        self._check_open()
        if self._needs_reset:
            raise RuntimeError("step() before reset(), or after the episode ended: call reset()")
        from dm_control.rl.control import PhysicsError
        raw = np.asarray(action)
        if raw.dtype.kind not in "biuf" or raw.shape != self.action_space.shape:
            raise ValueError(f"action of dtype {raw.dtype} and shape {raw.shape} is not allowed: it must be "
                             f"{self.action_space.shape[0]} real numbers")
        try:
            ts = self._env.step(raw.astype(np.float64))
        except PhysicsError as e:
            # the evaluator ends a diverged episode with the return earned before it
            self._needs_reset = True
            return self._obs.copy(), 0.0, True, False, {"episode_seed": self.task.episode_seed,
                                                        "diverged": str(e)}
        self._obs = ts.observation["observations"]
        terminated = truncated = False
        if ts.last():
            self._needs_reset = True
            terminated = ts.discount == 0.0
            truncated = not terminated     # dm_control ends with discount 1 at the time limit
        info = {"episode_seed": self.task.episode_seed,
                "reward_terms": {k: float(v) for k, v in self.task.reward_terms.items()}}
        return self._obs.copy(), float(ts.reward), terminated, truncated, info

    def render(self):
        if self.render_mode is None:
            gymnasium.logger.warn("render() without render_mode: make the environment with "
                                  "render_mode='rgb_array'")
            return None
        from mjvar.render.camera import TrackCamera
        if self._camera is None:
            camera = TrackCamera(self._env.physics, self.width, self.height)
            frame = camera.render()   # raises RenderBackendError if this backend cannot render
            self._camera = camera
            return frame
        return self._camera.render()

    # copy.deepcopy and pickle (vectorised-env libraries copy environments): everything but
    # the renderer, whose GL context belongs to this environment; a copy makes its own
    def __getstate__(self):
        self._check_open()   # a freed physics has no state to copy
        state = dict(self.__dict__)
        state["_camera"] = None
        state.pop("_gl", None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        if self.render_mode is not None:
            from mjvar.render import camera as render
            self._gl = render.import_gl()

    def close(self):
        if self._camera is not None:
            self._camera = None
            self._env.physics.free()   # the GL contexts now, not at exit
            self._closed = True


def make_env(controller=None, **kwargs) -> LocomotionEnv:
    """The registered ids' entry point. A function, not the class: `gymnasium.make` reads
    an entry point's `metadata` and, for a render_mode it does not list ("human",
    "rgb_array_list"), makes the environment with "rgb_array" behind a wrapper instead;
    with this entry point every render_mode reaches LocomotionEnv, which allows None and
    "rgb_array" only (docs/guide/gymnasium.md).

    controller: a controller file, ``zoo:NAME`` (mjvar.zoo) or a loaded Controller of this
    robot. The environment then has the controller's reward set, variations and reward
    weights (keywords given beside it win) and keeps it as ``env.unwrapped.controller``,
    whose ``act(obs)`` is the controller's action for an observation of this environment."""
    if controller is None:
        return LocomotionEnv(**kwargs)
    from mjvar.zoo import controller_file
    from mjvar.store.checkpoint import Controller, load_controller
    c = controller if isinstance(controller, Controller) else load_controller(controller_file(controller))
    robot = kwargs.get("robot")
    name = robot
    if isinstance(robot, str) and robot.endswith((".yaml", ".yml")):   # a robot of your own: its task file
        from mjvar.tasks import get_spec
        name = get_spec(robot).name
    if c.task != name:
        ids = {r: i for i, r in IDS.items()}
        raise ValueError(f"controller={controller!r} is a {c.task} controller and this environment is {robot}; make "
                         f"{ids.get(c.task, c.task)!r} with it")
    own = dict(reward=c.reward, reward_alive=c.reward_alive, reward_stall=c.reward_stall, **c.noise.keywords())
    env = LocomotionEnv(**{**own, **kwargs})
    env.controller = c
    return env


def register_envs() -> None:
    """Register the five ids (the `gymnasium.envs` entry point; also run on import)."""
    for env_id, robot in IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point="mjvar.gym:make_env",
                               kwargs={"robot": robot}, max_episode_steps=EPISODE_STEPS)


register_envs()
