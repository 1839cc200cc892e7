"""mjvar.gym: the dm_control tasks as Gymnasium environments."""
import os
import pathlib
import subprocess
import sys
import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

import mjvar.gym as G  # noqa: E402
import mjvar.tasks as T  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
ROBOT_IDS = list(G.IDS.items())


def make(env_id, **kw):
    return gymnasium.make(env_id, **kw)


def test_importing_mjvar_gym_registers_the_five_ids_with_the_1000_step_limit():
    assert set(G.IDS) == {f"mjvar/{n}-v0" for n in ("Hopper", "Walker2d", "HalfCheetah", "Ant", "Humanoid")}
    assert sorted(G.IDS.values()) == sorted(T.ROBOTS)
    for env_id in G.IDS:
        assert gymnasium.spec(env_id).max_episode_steps == 1000


def test_the_installed_package_declares_the_entry_point_gymnasium_loads_and_the_gym_extra():
    from importlib import metadata
    [entry] = [e for e in metadata.entry_points(group="gymnasium.envs") if e.name == "mjvar"]
    assert entry.load() is G.register_envs   # what gymnasium calls on its import
    G.register_envs()                        # ... idempotent
    assert gymnasium.spec("mjvar/Hopper-v0").entry_point is not None
    assert 'gymnasium>=1.0; extra == "gym"' in metadata.requires("mjvar")


def test_module_colon_id_makes_an_environment_without_an_import():
    env = gymnasium.make("mjvar.gym:mjvar/Hopper-v0")
    assert env.unwrapped.robot_spec.name == "hopper"
    env.close()


@pytest.mark.parametrize("env_id,robot", ROBOT_IDS)
def test_every_robot_passes_gymnasiums_env_checker_without_warnings(env_id, robot):
    env = make(env_id, reward="rl", init_noise=0.1, action_noise=0.01)
    with warnings.catch_warnings():
        warnings.simplefilter("error")   # check_env reports problems as warnings too
        check_env(env.unwrapped, skip_render_check=True)
    spec = T.get_spec(robot)
    assert env.observation_space.shape == (spec.obs_size,)
    assert env.observation_space.dtype == np.float64
    assert env.action_space.shape == (spec.act_size,)
    assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)
    env.close()


def _rollout_pair(robot, env_id, reward, seed, action_noise, episodes=2, max_steps=1000):
    """Step the Gymnasium env and `load(..., seed=seed)` with the same actions; yield the pairs."""
    gym_env = make(env_id, reward=reward, init_noise=0.1, action_noise=action_noise)
    dm_env = T.load(robot, reward=reward, init_noise=0.1, action_noise=action_noise, seed=seed)
    rng = np.random.default_rng(seed)
    for episode in range(episodes):
        obs, info = gym_env.reset(seed=seed if episode == 0 else None)
        ts = dm_env.reset()
        assert info["episode_seed"] == dm_env.task.episode_seed
        np.testing.assert_array_equal(obs, ts.observation["observations"])
        for _ in range(max_steps):
            a = rng.uniform(-1.2, 1.2, gym_env.action_space.shape)
            obs, reward, terminated, truncated, info = gym_env.step(a)
            ts = dm_env.step(a)
            yield obs, reward, terminated, truncated, info, ts, dm_env
            if ts.last():
                break


@pytest.mark.parametrize("env_id,robot", [ROBOT_IDS[0], ROBOT_IDS[2], ROBOT_IDS[4]])
@pytest.mark.parametrize("reward", ["ea", "rl"])
def test_episodes_equal_the_dm_control_task_step_by_step_for_the_same_seed(env_id, robot, reward):
    steps = 0
    for obs, r, terminated, truncated, info, ts, dm_env in _rollout_pair(
            robot, env_id, reward, seed=11, action_noise=0.3, max_steps=300):
        np.testing.assert_array_equal(obs, ts.observation["observations"])
        assert r == ts.reward
        assert info["reward_terms"] == pytest.approx(dm_env.task.reward_terms, abs=0, rel=0)
        assert terminated == (ts.last() and ts.discount == 0)
        assert truncated == (ts.last() and ts.discount != 0)
        steps += 1
    assert steps > 10


def test_reset_seed_is_reproducible_and_episode_seed_replays_one_episode():
    env = make("mjvar/Walker2d-v0")
    first = [env.reset(seed=5) for _ in range(1)] + [env.reset() for _ in range(2)]
    again = [env.reset(seed=5)] + [env.reset() for _ in range(2)]
    for (o1, i1), (o2, i2) in zip(first, again):
        np.testing.assert_array_equal(o1, o2)
        assert i1 == i2
    assert len({i["episode_seed"] for _, i in first}) == 3
    obs, info = env.reset(options={"episode_seed": 1234})
    dm_env = T.load("walker2d")
    dm_env.task.next_episode_seed = 1234
    np.testing.assert_array_equal(obs, dm_env.reset().observation["observations"])
    assert info["episode_seed"] == 1234


def test_a_fall_terminates_and_the_1000_step_limit_truncates():
    env = make("mjvar/Hopper-v0")            # R-EA Hopper falls within ~50 steps doing nothing
    env.reset(seed=0)
    for t in range(1000):
        _, _, terminated, truncated, _ = env.step(np.zeros(3))
        if terminated or truncated:
            break
    assert terminated and not truncated and t < 200
    env = make("mjvar/HalfCheetah-v0", reward="rl")   # R-RL HalfCheetah never ends early
    env.reset(seed=0)
    for t in range(1, 1001):
        _, _, terminated, truncated, _ = env.step(np.zeros(6))
        if terminated or truncated:
            break
    assert (t, terminated, truncated) == (1000, False, True)
    assert env.unwrapped.dm_env.task.step_count == 1000


def test_action_noise_is_added_by_the_task_as_in_dm_control():
    def run(noise):
        env = make("mjvar/HalfCheetah-v0", reward="rl", action_noise=noise)
        env.reset(seed=3)
        return np.array([env.step(np.full(6, 0.2, np.float32))[0] for _ in range(20)])
    assert not np.array_equal(run(0.0), run(0.3))
    np.testing.assert_array_equal(run(0.3), run(0.3))


@pytest.mark.parametrize("kwargs,words", [
    ({"reward": "ppo"}, ["reward='ppo'", "ea, rl"]),
    ({"init_noise": -0.1}, ["init_noise=-0.1", ">= 0"]),
    ({"action_noise": float("nan")}, ["action_noise=nan", "finite"]),
    ({"init_dist": "cauchy"}, ["init_dist='cauchy'", "uniform, gaussian"]),
    ({"schedule": "inc_episode"}, ["schedule='inc_episode'", "action_max"]),
    ({"render_mode": "depth_array"}, ["render_mode='depth_array'", "rgb_array"]),
    ({"render_mode": "rgb_array", "width": 0}, ["width=0", "[2, "]),
])
def test_bad_keywords_raise_naming_the_value_and_what_is_allowed(kwargs, words):
    with pytest.raises(ValueError) as e:
        # the class itself: gymnasium.make wraps an rgb_array env for render_mode="human"
        G.LocomotionEnv("hopper", **kwargs)
    for w in words:
        assert w in str(e.value), str(e.value)


def test_unknown_keywords_and_bad_seeds_are_refused_naming_the_allowed_ones():
    with pytest.raises(TypeError, match="'noise'.*allowed: reward, init_noise"):
        make("mjvar/Hopper-v0", noise=0.1)
    env = make("mjvar/Hopper-v0")
    with pytest.raises(ValueError, match=r"seed=-1 is not allowed.*\[0, 4294967295\]"):
        env.reset(seed=-1)
    with pytest.raises(ValueError, match=r"episode_seed=2\.5 is not allowed"):
        env.reset(options={"episode_seed": 2.5})
    with pytest.raises(ValueError, match="unknown reset option 'level'"):
        env.reset(options={"level": 1})


_RENDER_CHECK = r"""
import numpy as np, gymnasium, mjvar.gym
from gymnasium.utils.env_checker import check_env
from mjvar.render import camera as render
from mjvar.store.checkpoint import Controller
from mjvar.policy import MLPPolicy, Normalizer
from mjvar.variations import NoiseConfig
for env_id in ("mjvar/Hopper-v0", "mjvar/Humanoid-v0"):
    env = gymnasium.make(env_id, render_mode="rgb_array", width=64, height=48)
    check_env(env.unwrapped)
    env.close()
env = gymnasium.make("mjvar/HalfCheetah-v0", render_mode="rgb_array", width=96, height=64, reward="rl")
env.reset(options={"episode_seed": 3})
frame = env.render()
assert frame.shape == (64, 96, 3) and frame.dtype == np.uint8 and frame.std() > 10, frame.shape
# the same camera and settings as mjvar.render: its first frame (the reset state) is identical
c = Controller(task="halfcheetah", reward="rl", hidden=4, params=MLPPolicy(26, 6, 4).init_params(
    np.random.default_rng(0)), normalizer=Normalizer(26), noise=NoiseConfig())
frames, _ = render.render_episode(c, width=96, height=64, seed=3, steps=1)
assert np.array_equal(frames[0], frame), np.abs(frames[0].astype(int) - frame).max()
env.close()
print("ok")
"""


def test_rgb_array_rendering_passes_the_checker_and_matches_mjvar_render():
    env = dict(os.environ, MUJOCO_GL="egl", PYTHONPATH=str(ROOT))
    env.pop("PYOPENGL_PLATFORM", None)
    proc = subprocess.run([sys.executable, "-c", _RENDER_CHECK], env=env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0 and proc.stdout.strip().endswith("ok"), proc.stdout + proc.stderr


def test_every_noise_keyword_has_its_default_from_noise_config():
    """The adapter's noise keywords (variations.KEYWORDS) default to NoiseConfig's values:
    an environment made without them has the noise of a run without noise overrides."""
    import inspect

    from mjvar.gym import LocomotionEnv
    from mjvar.variations import KEYWORDS, NoiseConfig
    params = inspect.signature(LocomotionEnv.__init__).parameters
    assert set(KEYWORDS) <= set(params)
    default = NoiseConfig()
    assert {k: params[k].default for k in KEYWORDS} == {k: getattr(default, f) for k, f in KEYWORDS.items()}
