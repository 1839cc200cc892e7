"""The tasks as ordinary dm_env environments: conformance, determinism, bad input."""
import unittest

import dm_env
import numpy as np
import pytest
from dm_env import test_utils

import mjvar.tasks as T

ROBOTS = list(T.ROBOTS)   # the registry's paper robots (mjvar.tasks.registry)


# ---- dm_env conformance, with dm_env's own test mixin ------------------------------------

class _Conformance(test_utils.EnvironmentTestMixin):
    robot = None
    kwargs = {}
    steps = 300

    def make_object_under_test(self):
        return T.load(self.robot, seed=0, **self.kwargs)

    def make_action_sequence(self):
        # long enough, with random actions, to reach LAST (a fall or the time limit)
        rng = np.random.default_rng(0)
        n = self.environment.action_spec().shape[0]
        for _ in range(self.steps):
            yield rng.uniform(-1.0, 1.0, n)

    def test_action_sequence_reaches_an_episode_end(self):
        self.reset_environment()
        ends = 0
        for action in self.make_action_sequence():
            step = self.step_environment(action)
            ends += step.last()
        self.assertGreater(ends, 0)


class TestHopperConformsToDmEnv(_Conformance, unittest.TestCase):
    robot = "hopper"


class TestHopperRLDictObservationConformsToDmEnv(_Conformance, unittest.TestCase):
    robot = "hopper"
    kwargs = {"reward": "rl", "flat_observation": False}


class TestAntConformsToDmEnv(_Conformance, unittest.TestCase):
    robot = "ant"
    steps = 1100  # the time limit at the latest


class TestHalfCheetahRLConformsToDmEnv(_Conformance, unittest.TestCase):
    robot = "halfcheetah"
    kwargs = {"reward": "rl"}
    steps = 1100  # never ends early: the time limit


class TestWalker2dConformsToDmEnv(_Conformance, unittest.TestCase):
    robot = "walker2d"


class TestHumanoidConformsToDmEnv(_Conformance, unittest.TestCase):
    robot = "humanoid"


@pytest.mark.parametrize("name", ROBOTS)
def test_rewards_and_discounts_are_scalars_of_the_declared_specs(name):
    env = T.load(name, seed=0)
    ts = env.reset()
    assert ts.step_type == dm_env.StepType.FIRST and ts.reward is None
    ts = env.step(np.zeros(env.action_spec().shape))
    env.reward_spec().validate(ts.reward)
    env.discount_spec().validate(ts.discount)
    assert ts.observation["observations"].dtype == np.float64


# ---- determinism -------------------------------------------------------------------------

def rollout(env, actions, episodes=2):
    """Observations and rewards of `episodes` episodes under a fixed action sequence."""
    out = []
    for _ in range(episodes):
        ts = env.reset()
        obs, rew = [ts.observation["observations"].copy()], []
        for a in actions:
            ts = env.step(a)
            obs.append(ts.observation["observations"].copy())
            rew.append(ts.reward)
            if ts.last():
                break
        out.append((np.array(obs), np.array(rew)))
    return out


def _actions(n, steps=150, seed=0):
    return np.random.default_rng(seed).uniform(-1, 1, (steps, n))


@pytest.mark.parametrize("name", ["hopper", "ant", "humanoid"])
def test_same_seed_gives_a_bit_identical_episode(name):
    kw = dict(init_noise=0.1, action_noise=0.3)
    a = _actions(T.get_spec(name).act_size)
    first = rollout(T.load(name, seed=123, **kw), a)
    second = rollout(T.load(name, seed=123, **kw), a)
    for (o1, r1), (o2, r2) in zip(first, second):
        assert o1.shape == o2.shape
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)


@pytest.mark.parametrize("name", ["hopper", "ant"])
def test_different_seeds_give_different_episodes(name):
    kw = dict(init_noise=0.1, action_noise=0.3)
    a = _actions(T.get_spec(name).act_size)
    (o1, r1), = rollout(T.load(name, seed=1, **kw), a, episodes=1)
    (o2, r2), = rollout(T.load(name, seed=2, **kw), a, episodes=1)
    assert not np.array_equal(o1[0], o2[0])  # different initial postures
    n = min(len(r1), len(r2))
    assert not np.array_equal(r1[:n], r2[:n])


def test_successive_episodes_of_one_environment_differ():
    env = T.load("ant", seed=1, init_noise=0.1, action_noise=0.3)
    (o1, _), (o2, _) = rollout(env, _actions(8), episodes=2)
    assert not np.array_equal(o1[0], o2[0])


@pytest.mark.parametrize("name", ["hopper", "ant"])
def test_next_episode_seed_reproduces_the_episode_of_that_seed(name):
    kw = dict(init_noise=0.1, action_noise=0.3)
    a = _actions(T.get_spec(name).act_size)
    source = T.load(name, seed=77, **kw)
    source.reset()
    source.reset()  # the second episode, to show it is not just "the first of a seed"
    s = source.task.episode_seed
    source.task.next_episode_seed = s
    (o1, r1), = rollout(source, a, episodes=1)
    other = T.load(name, seed=999, **kw)
    other.task.next_episode_seed = s
    (o2, r2), = rollout(other, a, episodes=1)
    assert other.task.episode_seed == s == source.task.episode_seed
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(r1, r2)
    # and a different episode seed gives a different episode
    other.task.next_episode_seed = s + 1
    (o3, _), = rollout(other, a, episodes=1)
    assert not np.array_equal(o1[0], o3[0])


# ---- bad input ---------------------------------------------------------------------------

def _raises(match_all, fn, *args, **kw):
    with pytest.raises(ValueError) as info:
        fn(*args, **kw)
    msg = str(info.value)
    for piece in match_all:
        assert piece in msg, f"{piece!r} not in error message {msg!r}"


def test_unknown_robot_is_rejected_naming_it_and_the_five_robots():
    _raises(["snake", *ROBOTS], T.load, "snake")


def test_unknown_reward_is_rejected_naming_it_and_ea_rl():
    _raises(["'ga'", "ea", "rl"], T.load, "hopper", reward="ga")


def test_unknown_schedule_is_rejected_naming_it_and_the_schedules():
    _raises(["'linear'", "fixed", "inc_episode", "inc_generation"], T.load, "hopper", schedule="linear",
            action_max=0.5)


def test_unknown_init_dist_is_rejected_naming_it_and_the_distributions():
    _raises(["'normal'", "uniform", "gaussian"], T.load, "hopper", init_dist="normal")


@pytest.mark.parametrize("key,kw", [("init", {"init_noise": -0.1}), ("action", {"action_noise": -0.01}),
                                    ("action_max", {"schedule": "inc_episode", "action_max": -0.5})])
def test_negative_noise_level_is_rejected_naming_it(key, kw):
    value = next(iter(v for k, v in kw.items() if k != "schedule"))
    _raises([key, repr(value), ">= 0"], T.load, "ant", **kw)


@pytest.mark.parametrize("kw", [{"init_noise": float("nan")}, {"action_noise": float("inf")}])
def test_non_finite_noise_level_is_rejected(kw):
    _raises(["finite"], T.load, "ant", **kw)


@pytest.mark.parametrize("schedule", ["inc_episode", "inc_generation"])
def test_incremental_schedule_without_action_max_is_rejected(schedule):
    _raises([schedule, "action_max", "missing"], T.load, "hopper", schedule=schedule)


@pytest.mark.parametrize("name", ["hopper", "humanoid"])
@pytest.mark.parametrize("shape", [(2,), (20,), (1, 3), ()])
def test_action_of_wrong_shape_is_rejected_naming_both_shapes(name, shape):
    env = T.load(name, seed=0)
    env.reset()
    n = env.action_spec().shape[0]
    if shape == (1, 3):
        shape = (1, n)
    _raises([str(shape), f"({n},)"], env.step, np.zeros(shape))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_action_with_nan_or_inf_is_rejected(bad):
    env = T.load("ant", seed=0)
    env.reset()
    a = np.zeros(8)
    a[3] = bad
    _raises(["NaN", str(bad)], env.step, a)
