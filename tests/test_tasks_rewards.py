"""Rewards, termination and episode length (docs/guide/tasks.md "Rewards")."""
import mujoco
import numpy as np
import pytest

import mjvar.tasks as T
from conftest import floor_position, pybullet_parts
from mjvar import rewards as R

ROBOTS = list(T.ROBOTS)   # the registry's paper robots (mjvar.tasks.registry)
PLANAR = ["hopper", "walker2d", "halfcheetah"]
DT = 0.0165
# docs/guide/tasks.md "Rewards", R-RL: (alive bonus, electricity weight, stall weight, ends when fallen)
RL = {"hopper": (1.0, 2.0, 0.1, True), "walker2d": (1.0, 2.0, 0.1, True),
      "halfcheetah": (1.0, 2.0, 0.1, False), "ant": (1.0, 2.0, 0.1, True),
      "humanoid": (2.0, 8.5, 0.425, True)}
EA_KIND = {"hopper": "progress", "walker2d": "progress", "halfcheetah": "halfcheetah",
           "ant": "ant", "humanoid": "humanoid"}


def quiet_env(name, reward, **kw):
    kw.setdefault("init_noise", 0.0)
    kw.setdefault("action_noise", 0.0)
    return T.load(name, reward=reward, seed=0, **kw)


def body_mean_x(physics):
    return floor_position(physics)[0]


# ---- unit tests of the reward formulas ---------------------------------------------------

def batch():
    """Four constructed rows of 3 joints each."""
    return dict(
        progress=np.array([1.5, -0.5, 0.0, 2.0]),
        upright=np.array([True, False, True, False]),
        action=np.array([[1.0, -2.0, 0.5], [0.0, 0.0, 0.0], [0.3, 0.3, 0.3], [-1.0, 1.0, 3.0]]),
        joint_speed=np.array([[0.1, 0.2, -0.4], [1.0, 1.0, 1.0], [0.0, 0.0, 0.0], [0.5, -0.5, 0.1]]),
        joint_pos_norm=np.array([[0.995, -1.0, 0.5], [0.99, -0.99, 0.0], [1.2, -1.5, 0.2],
                                 [0.0, 0.0, 0.0]]),
        angle_to_target=np.array([0.0, 0.5, -1.0, np.pi]),
    )


# hand-computed per row: mean |a * 0.1qdot|, mean a^2, joints with |q| > 0.99, sum max(0,|q|-1)
ELEC = np.array([(0.1 + 0.4 + 0.2) / 3, 0.0, 0.0, (0.5 + 0.5 + 0.3) / 3])
STALL = np.array([(1 + 4 + 0.25) / 3, 0.0, 0.09, (1 + 1 + 9) / 3])
LIMITS = np.array([2.0, 0.0, 2.0, 0.0])  # 0.99 exactly is not beyond
EXCESS = np.array([0.0, 0.0, 0.2 + 0.5, 0.0])


@pytest.mark.parametrize("name", ROBOTS)
def test_rl_terms_have_designs_signs_and_weights(name):
    alive, w_elec, w_stall, _ = RL[name]
    b = batch()
    terms = R.reward_terms("rl", T.get_spec(name).rewards, **b)
    assert set(terms) == {"progress", "alive", "electricity", "stall", "joints_at_limit"}
    np.testing.assert_allclose(terms["progress"], b["progress"])
    np.testing.assert_allclose(terms["alive"], [alive, -1.0, alive, -1.0])
    np.testing.assert_allclose(terms["electricity"], -w_elec * ELEC, rtol=1e-12)
    np.testing.assert_allclose(terms["stall"], -w_stall * STALL, rtol=1e-12)
    np.testing.assert_allclose(terms["joints_at_limit"], -0.1 * LIMITS)
    expected = b["progress"] + np.array([alive, -1, alive, -1]) - w_elec * ELEC - w_stall * STALL - 0.1 * LIMITS
    np.testing.assert_allclose(R.total(terms), expected, rtol=1e-12)


@pytest.mark.parametrize("name", ROBOTS)
def test_each_robot_uses_its_designated_ea_formula(name):
    assert T.get_spec(name).rewards.ea_kind == EA_KIND[name]


def _params(kind):
    """The R-EA constants of the robot of that kind (Ant's and Humanoid's carry their alive
    bonus and stall weight; the others have none)."""
    robot = {"progress": "hopper", "halfcheetah": "halfcheetah", "ant": "ant", "humanoid": "humanoid"}[kind]
    return T.get_spec(robot).rewards


def test_ea_hopper_walker_reward_is_progress_alone():
    b = batch()
    terms = R.reward_terms("ea", _params("progress"), **b)
    assert set(terms) == {"progress"}
    np.testing.assert_allclose(R.total(terms), b["progress"])


def test_ea_halfcheetah_reward_is_progress_minus_0_1_per_joint_at_limit():
    b = batch()
    terms = R.reward_terms("ea", _params("halfcheetah"), **b)
    np.testing.assert_allclose(terms["joints_at_limit"], -0.1 * LIMITS)
    np.testing.assert_allclose(R.total(terms), b["progress"] - 0.1 * LIMITS, rtol=1e-12)


def test_ea_ant_reward_is_progress_plus_0_01_minus_0_01_stall_minus_0_1_limits():
    b = batch()
    terms = R.reward_terms("ea", _params("ant"), **b)
    np.testing.assert_allclose(terms["alive"], 0.01)
    np.testing.assert_allclose(terms["stall"], -0.01 * STALL, rtol=1e-12)
    np.testing.assert_allclose(terms["joints_at_limit"], -0.1 * LIMITS)
    np.testing.assert_allclose(R.total(terms), b["progress"] + 0.01 - 0.01 * STALL - 0.1 * LIMITS,
                               rtol=1e-12)


def test_ea_humanoid_reward_has_all_six_terms_with_their_weights():
    b = batch()
    terms = R.reward_terms("ea", _params("humanoid"), **b)
    np.testing.assert_allclose(terms["alive"], 0.75)
    np.testing.assert_allclose(terms["stall"], -0.01 * STALL, rtol=1e-12)
    np.testing.assert_allclose(terms["joints_at_limit"], -0.1 * LIMITS)
    np.testing.assert_allclose(terms["joint_excess"], -10.0 * EXCESS, rtol=1e-12)
    np.testing.assert_allclose(terms["heading"], -0.1 * b["angle_to_target"] ** 2, rtol=1e-12)
    expected = (b["progress"] + 0.75 - 0.01 * STALL - 0.1 * LIMITS - 10.0 * EXCESS
                - 0.1 * b["angle_to_target"] ** 2)
    np.testing.assert_allclose(R.total(terms), expected, rtol=1e-12)


def test_ea_humanoid_with_the_authors_weights_has_alive_1_and_no_stall_cost():
    b = batch()
    params = R.weighted_params("humanoid", _params("humanoid"), "ea", R.RewardWeights(alive=1.0, stall=0.0))
    terms = R.reward_terms("ea", params, **b)
    assert list(terms) == list(R.reward_terms("ea", _params("humanoid"), **b))   # the same six terms
    np.testing.assert_array_equal(terms["alive"], 1.0)
    np.testing.assert_array_equal(terms["stall"], 0.0)
    expected = b["progress"] + 1.0 - 0.1 * LIMITS - 10.0 * EXCESS - 0.1 * b["angle_to_target"] ** 2
    np.testing.assert_allclose(R.total(terms), expected, rtol=1e-12)


@pytest.mark.parametrize("name", ROBOTS)
def test_rl_weights_replace_the_alive_bonus_when_upright_and_the_stall_cost(name):
    b = batch()
    params = R.weighted_params(name, T.get_spec(name).rewards, "rl", R.RewardWeights(alive=3.0, stall=0.5))
    terms = R.reward_terms("rl", params, **b)
    np.testing.assert_allclose(terms["alive"], [3.0, -1.0, 3.0, -1.0])   # fallen: -1 as before
    np.testing.assert_allclose(terms["stall"], -0.5 * STALL, rtol=1e-12)
    np.testing.assert_allclose(terms["electricity"], -RL[name][1] * ELEC, rtol=1e-12)   # untouched


@pytest.mark.parametrize("name", ROBOTS)
def test_unset_weights_leave_each_robots_own_constants(name):
    params = T.get_spec(name).rewards
    for reward in ("ea", "rl"):
        assert R.weighted_params(name, params, reward, R.RewardWeights()) == params


def test_the_robots_with_ea_weights_are_those_whose_ea_has_alive_and_stall_terms():
    have = tuple(n for n in ROBOTS if T.get_spec(n).rewards.ea_alive is not None)
    assert have == R.EA_WEIGHTED
    assert all((T.get_spec(n).rewards.ea_stall is not None) == (n in have) for n in ROBOTS)
    assert (T.get_spec("ant").rewards.ea_alive, T.get_spec("ant").rewards.ea_stall) == (0.01, 0.01)
    assert (T.get_spec("humanoid").rewards.ea_alive, T.get_spec("humanoid").rewards.ea_stall) == (0.75, 0.01)


@pytest.mark.parametrize("name", ["hopper", "walker2d", "halfcheetah"])
@pytest.mark.parametrize("key", ["alive", "stall"])
def test_ea_weights_are_refused_for_robots_whose_ea_has_no_such_term(name, key):
    with pytest.raises(ValueError, match=rf"^reward_{key}=1 is not allowed with task={name} reward=ea: "
                                         rf"{name}'s R-EA has no {key} term; allowed for reward=ea on ant "
                                         r"and humanoid and for reward=rl on every robot$"):
        T.load(name, reward="ea", **{f"reward_{key}": 1.0})
    T.load(name, reward="rl", **{f"reward_{key}": 1.0})   # R-RL has both terms on every robot


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -0.1, 10.5, True, "1.0", [1.0]])
@pytest.mark.parametrize("key", ["alive", "stall"])
def test_weights_must_be_finite_numbers_in_0_to_10(key, value):
    with pytest.raises(ValueError, match=rf"^reward_{key}=.* is not allowed: it must be null \(the robot's own "
                                         r"value\) or a finite number in \[0, 10\]$"):
        T.load("humanoid", reward="ea", **{f"reward_{key}": value})


@pytest.mark.parametrize("reward", ["ea", "rl"])
def test_the_environments_reward_terms_use_the_weights(reward):
    env = quiet_env("humanoid", reward, reward_alive=1.25, reward_stall=0.0)
    env.reset()
    ts = env.step(np.full(env.action_spec().shape, 0.3))
    assert env.task.reward_terms["alive"] == 1.25 and env.task.reward_terms["stall"] == 0.0
    assert ts.reward == pytest.approx(sum(env.task.reward_terms.values()), abs=1e-12)
    plain = quiet_env("humanoid", reward)
    plain.reset()
    plain.step(np.full(env.action_spec().shape, 0.3))
    assert plain.task.reward_terms["alive"] == (0.75 if reward == "ea" else 2.0)
    assert plain.task.reward_terms["stall"] < 0.0


def test_progress_is_the_approach_speed_to_the_target():
    np.testing.assert_allclose(R.progress(np.array([10.0, 10.0]), np.array([9.0, 10.5]), 0.5), [2.0, -1.0])


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("reward", ["rl", "ea"])
def test_termination_rule_per_reward_set(name, reward):
    up = np.array([True, False, True, False])
    ends = R.terminated(reward, T.get_spec(name).rewards, up)
    if reward == "rl" and not RL[name][3]:
        np.testing.assert_array_equal(ends, False)
    else:
        np.testing.assert_array_equal(ends, ~up)


# ---- rewards on constructed situations ---------------------------------------------------

@pytest.mark.parametrize("name", ROBOTS)
def test_rl_upright_robot_standing_still_earns_the_alive_bonus(name):
    env = quiet_env(name, "rl")
    env.reset()
    ts = env.step(np.zeros(env.action_spec().shape))
    assert env.task.reward_terms["alive"] == RL[name][0]
    assert ts.reward == pytest.approx(sum(env.task.reward_terms.values()), abs=1e-12)
    assert not ts.last()


@pytest.mark.parametrize("name", PLANAR)
@pytest.mark.parametrize("reward", ["rl", "ea"])
@pytest.mark.parametrize("vx", [1.0, -2.0])
def test_progress_is_about_the_forward_velocity_of_a_planar_robot(name, reward, vx):
    env = quiet_env(name, reward)
    env.reset()
    p = env.physics
    p.named.data.qpos["rootz"] += 0.3  # in the air: nothing slows it within one step
    p.named.data.qvel["rootx"] = vx
    p.forward()
    x0 = body_mean_x(p)
    env.step(np.zeros(env.action_spec().shape))
    measured = (body_mean_x(p) - x0) / DT
    assert env.task.reward_terms["progress"] == pytest.approx(measured, rel=1e-3)
    # PyBullet's mean counts the floor among its N parts: (N-1)/N of the speed
    n = pybullet_parts(name)
    assert env.task.reward_terms["progress"] == pytest.approx(vx * (n - 1) / n, rel=0.05)


@pytest.mark.parametrize("name", ["ant", "humanoid"])
def test_progress_counts_motion_towards_the_target_not_sideways(name):
    env = quiet_env(name, "rl")
    for v, expected in (([1.0, 0.0], 1.0), ([0.0, 1.0], 0.0)):
        env.reset()
        p = env.physics
        p.data.qpos[2] += 0.3
        p.data.qvel[0:2] = v
        p.forward()
        x0 = body_mean_x(p)
        env.step(np.zeros(env.action_spec().shape))
        n = pybullet_parts(name)
        assert env.task.reward_terms["progress"] == pytest.approx(expected * (n - 1) / n, abs=0.05)
        assert env.task.reward_terms["progress"] == pytest.approx((body_mean_x(p) - x0) / DT, abs=1e-3)


def _pitch(quat):
    w, x, y, z = quat
    return np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))


def fallen_by_design(name, physics):
    """The upright test (docs/guide/tasks.md "Rewards"), computed from the raw MuJoCo state."""
    m, d = physics.model.ptr, physics.data.ptr
    torso = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "torso")
    z, pitch = d.xpos[torso, 2], _pitch(d.xquat[torso])
    if name in ("hopper", "walker2d"):
        return not (z > 0.8 and abs(pitch) < 1.0)
    if name == "ant":
        return not z > 0.26
    if name == "humanoid":
        return not z > 0.78
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    bad = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in ("fthigh", "fshin", "bthigh", "bshin")}
    touching = any(
        (c.geom1 == floor and m.geom_bodyid[c.geom2] in bad) or (c.geom2 == floor and m.geom_bodyid[c.geom1] in bad)
        for c in (d.contact[i] for i in range(d.ncon)))
    return not (abs(pitch) < 1.0 and not touching)


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("reward", ["rl", "ea"])
def test_episode_ends_exactly_when_the_robot_falls_where_design_says_so(name, reward):
    env = T.load(name, reward=reward, seed=21, init_noise=0.1, action_noise=0.3)
    rng = np.random.default_rng(21)
    n = env.action_spec().shape[0]
    falls = ends = 0
    ts = env.reset()
    episode = 0
    for _ in range(1500):
        if ts.last():
            ts = env.reset()
            episode += 1
        # random actions, and every other episode none (the Ant falls onto its belly then)
        ts = env.step(rng.uniform(-1, 1, n) * (episode % 2 == 0))
        fallen = fallen_by_design(name, env.physics)
        falls += fallen
        if reward == "rl":
            assert env.task.reward_terms["alive"] == (-1.0 if fallen else RL[name][0])
        should_end = fallen and (reward == "ea" or RL[name][3])
        if should_end:
            assert ts.last() and ts.discount == 0.0
            ends += 1
        elif ts.last():
            assert ts.discount == 1.0 and env.task.step_count == 1000  # time limit only
    assert falls > 0, "the random rollout should have fallen at least once"
    if reward == "ea" or RL[name][3]:
        assert ends > 0


@pytest.mark.parametrize("name", ["hopper", "walker2d"])
@pytest.mark.parametrize("reward", ["rl", "ea"])
def test_a_pitched_torso_ends_the_episode_at_once(name, reward):
    env = quiet_env(name, reward)
    env.reset()
    p = env.physics
    p.named.data.qpos["rootz"] += 0.5
    p.named.data.qpos["rooty"] = 1.2
    p.forward()
    ts = env.step(np.zeros(env.action_spec().shape))
    assert ts.last() and ts.discount == 0.0
    if reward == "rl":
        assert env.task.reward_terms["alive"] == -1.0


@pytest.mark.parametrize("name", ["ant", "humanoid"])
@pytest.mark.parametrize("reward", ["rl", "ea"])
def test_a_low_torso_ends_the_episode(name, reward):
    # lying on its side/back, the torso drops below the upright test's height bound
    env = quiet_env(name, reward)
    env.reset()
    p = env.physics
    p.data.qpos[2] += 0.5
    p.data.qpos[3:7] = [np.cos(np.pi / 2), np.sin(np.pi / 2), 0.0, 0.0]  # upside down
    p.forward()
    n = env.action_spec().shape[0]
    for step in range(1, 200):
        ts = env.step(np.zeros(n))
        if ts.last():
            break
    assert ts.last() and ts.discount == 0.0
    torso = p.model.name2id("torso", "body")
    assert p.data.xpos[torso, 2] <= {"ant": 0.26, "humanoid": 0.78}[name]


def _flipped_cheetah(reward):
    env = quiet_env("halfcheetah", reward)
    env.reset()
    p = env.physics
    p.named.data.qpos["rootz"] += 0.6
    p.named.data.qpos["rooty"] = -2.0  # nose up past vertical: |pitch| > 1
    p.forward()
    return env


def test_flipped_halfcheetah_under_rl_runs_all_1000_steps():
    env = _flipped_cheetah("rl")
    alive, steps = [], 0
    while True:
        ts = env.step(np.zeros(6))
        steps += 1
        alive.append(env.task.reward_terms["alive"])
        if ts.last():
            break
    assert steps == 1000 and ts.discount == 1.0
    assert alive[0] == -1.0 and sum(a == -1.0 for a in alive) > 5


def test_flipped_halfcheetah_under_ea_ends_at_once():
    env = _flipped_cheetah("ea")
    ts = env.step(np.zeros(6))
    assert ts.last() and ts.discount == 0.0


# ---- episode length ----------------------------------------------------------------------

def test_episode_lasts_1000_steps_when_it_does_not_end_early():
    # R-RL HalfCheetah never ends early, though with zero actions it collapses (PyBullet's does)
    env = T.load("halfcheetah", reward="rl", seed=0, init_noise=0.0, action_noise=0.01)
    ts = env.reset()
    steps = 0
    while not ts.last():
        ts = env.step(np.zeros(6))
        steps += 1
        assert steps <= 1000
    assert steps == 1000
    assert ts.discount == 1.0  # a time limit, not a termination
    assert env.physics.data.time == pytest.approx(1000 * DT, rel=1e-9)
    # the next step starts a new episode
    assert env.step(np.zeros(6)).first()


def test_zero_action_halfcheetah_collapses_and_under_ea_its_episode_ends():
    # PyBullet's cheetah cannot stand for free: no joint springs, 10 kg feet
    env = T.load("halfcheetah", reward="ea", seed=0, init_noise=0.1, action_noise=0.0)
    ts = env.reset()
    for steps in range(1, 1001):
        ts = env.step(np.zeros(6))
        if ts.last():
            break
    assert ts.discount == 0.0 and steps < 100


def test_random_halfcheetah_under_rl_also_lasts_1000_steps():
    env = T.load("halfcheetah", reward="rl", seed=3, init_noise=0.1, action_noise=0.6)
    rng = np.random.default_rng(3)
    env.reset()
    for steps in range(1, 1001):
        ts = env.step(rng.uniform(-1, 1, 6))
        if ts.last():
            break
    assert steps == 1000 and ts.discount == 1.0


def test_a_runaway_step_is_a_physics_error_of_the_environment_as_in_the_evaluator():
    from dm_control.rl.control import PhysicsError
    env = quiet_env("hopper", "ea")
    env.reset()
    env.physics.model.opt.gravity[:] = (1e5, 0.0, -9.81)
    with pytest.raises(PhysicsError, match="runaway physics: the torso moves at .* m/s"):
        env.step(np.zeros(3))
