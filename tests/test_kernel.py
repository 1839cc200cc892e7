"""The compiled kernel (mjvar/kernel/kernel.c) against the numpy reference formulas.

The dm_control task, MLPPolicy.act and the population evaluator all run the kernel, so
their mutual exactness is by construction (tests/test_evaluator.py checks it end to end).
Here the kernel is held to the readable numpy definitions in mjvar.tasks.robots and
mjvar.rewards on many random states, and its build is checked.
"""
import ctypes
import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest

import mjvar.tasks as T
from mjvar.kernel import native as _native
from mjvar import rewards as R
from mjvar.policy import MLPPolicy
from mjvar.tasks import robots
from mjvar.tasks.base import make_physics

ROBOTS = list(T.ROBOTS)   # the registry's paper robots (mjvar.tasks.registry)
TOL = dict(rtol=1e-12, atol=1e-12)


def random_states(name, n, seed):
    """Physics in n random (often unphysical) states: random joint angles beyond the
    limits, random velocities, random heights and headings, some parts on the floor."""
    spec = T.get_spec(name)
    physics = make_physics(spec)
    m, d = physics.model.ptr, physics.data.ptr
    lay = physics.layout
    rng = np.random.default_rng(seed)
    key = lay.home_qpos
    for _ in range(n):
        qpos = key.copy()
        qpos[lay.joint_qpos] += rng.uniform(-1.5, 1.5, len(lay.joint_qpos))
        if m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE:
            qpos[:3] += rng.uniform(-3, 3, 3) * [1, 1, 0.3]
            quat = rng.standard_normal(4)
            qpos[3:7] = quat / np.linalg.norm(quat)
        else:
            qpos[:3] += rng.uniform(-1, 1, 3) * [3, 0.5, 1.5]
        d.qpos[:] = qpos
        d.qvel[:] = rng.standard_normal(m.nv) * 3
        mujoco.mj_forward(m, d)
        yield physics


@pytest.mark.parametrize("name", ROBOTS)
def test_kernel_observation_equals_the_numpy_reference(name):
    spec = T.get_spec(name)
    for i, physics in enumerate(random_states(name, 40, seed=1)):
        robot = robots.make_robot(spec, physics.layout, physics.model.ptr, "ea")
        q = physics.quantities()
        z0 = 0.3 * i / 40
        ref = robots.observe(q, np.array([z0]), robots.angle_to_target(q))[0]
        obs = np.empty(spec.obs_size)
        z, dist = _native.observe(robot, physics.kernel_sim(), z0, obs)
        np.testing.assert_allclose(obs, ref, **TOL)
        assert z == q.torso_z[0]
        np.testing.assert_allclose(dist, robots.target_distance(q)[0], **TOL)


@pytest.mark.parametrize("reward", ["ea", "rl"])
@pytest.mark.parametrize("name", ROBOTS)
def test_kernel_reward_terms_and_termination_equal_the_numpy_reference(name, reward):
    _check_reward_terms(name, reward, R.RewardWeights(), n=40)


# reward.alive / reward.stall wherever the reward set's formula has the terms
WEIGHTED = [(n, "ea", w) for n in R.EA_WEIGHTED for w in (R.RewardWeights(1.0, 0.0), R.RewardWeights(0.3, 0.7))] \
    + [(n, "rl", R.RewardWeights(2.5, 0.0)) for n in ROBOTS] + [("hopper", "rl", R.RewardWeights(stall=1.5))]


@pytest.mark.parametrize("name,reward,weights", WEIGHTED, ids=[f"{n}-{r}-{w.alive}-{w.stall}" for n, r, w in WEIGHTED])
def test_kernel_reward_terms_with_reward_weights_equal_the_numpy_reference(name, reward, weights):
    _check_reward_terms(name, reward, weights, n=15)


def _check_reward_terms(name, reward, weights, n):
    spec = T.get_spec(name)
    params = R.weighted_params(name, spec.rewards, reward, weights)
    rng = np.random.default_rng(2)
    ended = []
    for physics in random_states(name, n, seed=3):
        robot = robots.make_robot(spec, physics.layout, physics.model.ptr, reward, weights)
        q = physics.quantities()
        dist_prev = robots.target_distance(q)[0] + rng.normal(0, 0.05)
        action = rng.normal(0, 1.5, spec.act_size)
        up = robots.upright(spec, physics.layout, q)
        ref = R.reward_terms(reward, params,
                             progress=R.progress(np.array([dist_prev]), robots.target_distance(q), robots.CONTROL_DT),
                             upright=up, action=action[None], joint_speed=q.joint_speed,
                             joint_pos_norm=q.joint_pos, angle_to_target=robots.angle_to_target(q))
        total, terms, dist, done = _native.reward(robot, physics.kernel_sim(), dist_prev, action)
        assert list(terms) == list(ref)
        for k in ref:
            np.testing.assert_allclose(terms[k], ref[k][0], **TOL, err_msg=k)
        np.testing.assert_allclose(total, R.total(ref)[0], **TOL)
        # the weights themselves, not only kernel == reference
        if weights.alive is not None:
            assert terms["alive"] == (weights.alive if reward == "ea" or up[0] else -1.0)
        if weights.stall is not None:
            np.testing.assert_allclose(terms["stall"], -weights.stall * np.mean(action ** 2), **TOL)
        assert done == bool(R.terminated(reward, spec.rewards, up)[0])
        ended.append(done)
    if not (reward == "rl" and name == "halfcheetah"):
        assert any(ended) and not all(ended), "the random states should include upright and fallen ones"


@pytest.mark.parametrize("o,a,h", [(15, 3, 50), (44, 17, 250), (3, 1, 7)])
def test_kernel_policy_equals_the_matrix_formula(o, a, h):
    pol = MLPPolicy(o, a, h)
    rng = np.random.default_rng(o + h)
    params = rng.standard_normal((6, pol.num_params)) * 0.3
    w = pol.unflatten(params)
    obs = rng.uniform(-5, 5, (6, o))
    ref = np.stack([np.tanh(obs[i] @ w.W1[i] + w.b1[i]) @ w.W2[i] + w.b2[i] for i in range(6)])
    np.testing.assert_allclose(pol.act(w, obs), ref, rtol=1e-12, atol=1e-12)


def test_weights_that_are_not_views_of_one_matrix_give_the_same_actions():
    pol = MLPPolicy(5, 2, 4)
    params = np.random.default_rng(0).standard_normal((3, pol.num_params))
    w = pol.unflatten(params)
    copies = type(w)(*(np.array(x, order="C") for x in w))   # four separate arrays
    obs = np.random.default_rng(1).standard_normal((3, 5))
    assert np.array_equal(pol.act(copies, obs), pol.act(w, obs))
    # a slice of a larger population is read in place, with the larger row stride
    wide = np.zeros((3, pol.num_params + 7))
    wide[:, :pol.num_params] = params
    assert np.array_equal(pol.act(pol.unflatten(wide[:, :pol.num_params]), obs), pol.act(w, obs))


def test_the_kernel_is_built_into_the_cache_folder_once(tmp_path):
    code = "from mjvar.kernel import native as _native; print(_native.cached_library())"
    env = dict(os.environ, MJVAR_CACHE=str(tmp_path))
    first = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    path = first.stdout.strip()
    assert os.path.dirname(path) == str(tmp_path) and os.path.exists(path)
    mtime = os.path.getmtime(path)
    again = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert again.stdout.strip() == path and os.path.getmtime(path) == mtime
    assert [p.name for p in tmp_path.iterdir()] == [os.path.basename(path)]   # no temporary left


def test_a_missing_compiler_is_a_clear_error(tmp_path):
    code = "from mjvar.kernel import native as _native; _native.cached_library()"
    env = dict(os.environ, MJVAR_CACHE=str(tmp_path), PATH=str(tmp_path), CC="")
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert res.returncode != 0
    assert "found no C compiler" in res.stderr and "apt-get install gcc" in res.stderr


# ---- the kernel's facts, read by Python -------------------------------------------------

def test_the_kernels_reward_formulas_are_the_ones_the_robots_use():
    kinds = _native.reward_kinds()
    assert set(kinds) == {"rl"} | {s.rewards.ea_kind for s in T.SPECS.values()}
    assert sorted(k for k, _ in kinds.values()) == list(range(len(kinds)))   # numbered in order
    assert kinds["rl"][1] == ("progress", "alive", "electricity", "stall", "joints_at_limit")
    assert kinds["humanoid"][1] == ("progress", "alive", "stall", "joints_at_limit", "joint_excess", "heading")


def test_the_exported_limits_are_the_c_structs_array_sizes():
    """mjv_limits against the compiled Robot's field offsets (mjv_layout): two exports of
    the kernel that must agree, and the ctypes Robot is declared from the first."""
    lim = _native.limits()
    assert set(lim) == {"MAXJ", "MAXC", "MAXP"}
    off = _native.kernel_layout(_native.lib())["Robot"][1]
    i, d = ctypes.sizeof(ctypes.c_int), ctypes.sizeof(ctypes.c_double)
    assert off["bad"] - off["s_contact"] == i * lim["MAXC"]
    assert off["jv"] - off["jq"] == i * lim["MAXJ"] and off["jhalf"] - off["jmid"] == d * lim["MAXJ"]
    assert off["has_z0"] - off["part_site"] == i * lim["MAXP"]


def test_a_robot_beyond_the_kernels_limits_is_refused_naming_them():
    spec = T.get_spec("hopper")
    physics = make_physics(spec)
    lay = physics.layout
    lay.part_sites = np.zeros(_native.limits()["MAXP"] + 1, dtype=int)
    with pytest.raises(ValueError, match=r"hopper: the kernel handles at most 32 actuators, 8 contacts and 48 part"):
        robots.make_robot(spec, lay, physics.model.ptr, "ea")


def test_the_parts_count_is_the_one_rule_of_robots_and_the_kernel_divides_by_it():
    spec = T.get_spec("ant")
    physics = make_physics(spec)
    lay = physics.layout
    robot = robots.make_robot(spec, lay, physics.model.ptr, "ea")
    assert robot.nparts == lay.n_parts == robots.n_parts(lay.part_sites) == len(lay.part_sites) + 1
    assert robot.npart_sites == len(lay.part_sites)
