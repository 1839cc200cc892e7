"""The five robots compile, have docs/guide/robots.md's sizes and are numerically stable."""
import mujoco
import numpy as np
import pytest

import mjvar.tasks as T

SIZES = {"hopper": (15, 3), "walker2d": (22, 6), "halfcheetah": (26, 6), "ant": (28, 8),
         "humanoid": (44, 17)}
ROBOTS = list(SIZES)


def test_the_five_robots_of_design_are_exactly_the_ones_offered():
    assert sorted(T.ROBOTS) == sorted(SIZES)


@pytest.mark.parametrize("name", ROBOTS)
def test_observation_and_action_sizes_match_design(name):
    obs_size, act_size = SIZES[name]
    env = T.load(name, seed=0)
    assert env.action_spec().shape == (act_size,)
    np.testing.assert_array_equal(env.action_spec().minimum, -1.0)
    np.testing.assert_array_equal(env.action_spec().maximum, 1.0)
    ts = env.reset()
    assert env.observation_spec()["observations"].shape == (obs_size,)
    assert ts.observation["observations"].shape == (obs_size,)
    ts = env.step(np.zeros(act_size))
    assert ts.observation["observations"].shape == (obs_size,)
    assert env.physics.model.nu == act_size


@pytest.mark.parametrize("name", ["hopper", "ant"])
def test_observation_spec_is_available_before_the_first_reset(name):
    obs_size, _ = SIZES[name]
    env = T.load(name, seed=0)
    assert env.observation_spec()["observations"].shape == (obs_size,)
    grouped = T.load(name, seed=0, flat_observation=False)
    spec = grouped.observation_spec()
    ts = grouped.reset()
    assert {k: v.shape for k, v in spec.items()} == {k: v.shape for k, v in ts.observation.items()}


def _floor_and_robot_geoms(physics):
    m = physics.model.ptr
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    assert floor >= 0, "every model has a geom named 'floor'"
    robot = [g for g in range(m.ngeom) if m.geom_bodyid[g] != 0]
    return floor, robot


def _random_rollout(name, steps, seed, **kw):
    """Random actions, reset after each episode end; yields (timestep, physics) per step.

    MuJoCo warnings are collected before every reset (a reset clears them)."""
    env = T.load(name, seed=seed, **kw)
    rng = np.random.default_rng(seed)
    n = env.action_spec().shape[0]
    warnings = np.zeros(len(env.physics.data.warning), dtype=np.int64)
    ts = env.reset()
    episodes = 1
    for _ in range(steps):
        if ts.last():
            warnings += [w.number for w in env.physics.data.warning]
            ts = env.reset()
            episodes += 1
        ts = env.step(rng.uniform(-1.0, 1.0, n))
        yield ts, env.physics, warnings, episodes
    warnings += [w.number for w in env.physics.data.warning]


@pytest.mark.parametrize("name", ROBOTS)
def test_1000_random_steps_give_no_nan_and_no_mujoco_warnings(name):
    # strongest paper conditions: posture noise 0.1, action noise 0.6
    last = None
    for ts, physics, warnings, episodes in _random_rollout(name, 1000, seed=3, init_noise=0.1,
                                                          action_noise=0.6):
        d = physics.data
        assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel)), "state became NaN/inf"
        assert np.all(np.isfinite(d.qacc))
        assert np.all(np.isfinite(ts.observation["observations"]))
        assert np.isfinite(ts.reward)
        last = warnings
    # the generator has added the final episode's warnings after the loop ended
    assert last is not None
    names = [mujoco.mjtWarning(i).name for i in range(len(last))]
    assert not last.any(), {n: int(c) for n, c in zip(names, last) if c}


@pytest.mark.parametrize("name", ROBOTS)
def test_observations_stay_inside_plus_minus_5_during_random_episodes(name):
    seen = []
    for ts, *_ in _random_rollout(name, 1000, seed=4, init_noise=0.1, action_noise=0.3):
        seen.append(ts.observation["observations"])
    seen = np.array(seen)
    assert seen.min() >= -5.0 and seen.max() <= 5.0
    # the rollout is lively enough for the bound to be meaningful (velocities move)
    assert np.abs(seen).max() > 1.0


# PyBullet's reset: the torso at its file height (the torso's centre of mass for Humanoid)
TORSO_Z = {"hopper": 1.25, "walker2d": 1.25, "halfcheetah": 0.7, "ant": 0.75, "humanoid": 1.4}


@pytest.mark.parametrize("name", ROBOTS)
def test_noiseless_reset_is_pybullets_joints_at_zero_torso_at_file_height_above_the_floor(name):
    env = T.load(name, seed=0, init_noise=0.0, action_noise=0.0)
    env.reset()
    physics = env.physics
    m, d = physics.model.ptr, physics.data.ptr
    np.testing.assert_array_equal(physics.data.qvel, 0.0)
    # every actuated joint at 0, even where 0 lies outside its range (PyBullet's reset)
    joints = m.actuator_trnid[:, 0]
    np.testing.assert_array_equal(physics.data.qpos[m.jnt_qposadr[joints]], 0.0)
    torso = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "torso")
    assert physics.data.xpos[torso, 2] == pytest.approx(TORSO_Z[name], abs=1e-9)
    floor, robot = _floor_and_robot_geoms(physics)
    dist = [mujoco.mj_geomDistance(m, d, floor, g, 1.0, None) for g in robot]
    assert min(dist) > -1e-3, f"a robot geom starts {-min(dist)} m inside the floor"
    # and the robot starts from its home keyframe
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home")
    np.testing.assert_array_equal(physics.data.qpos, m.key_qpos[key])


def test_humanoid_starts_without_touching_itself_and_its_links_can_collide():
    env = T.load("humanoid", seed=0, init_noise=0.0, action_noise=0.0)
    env.reset()
    m, d = env.physics.model.ptr, env.physics.data.ptr
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    self_contacts = [c for c in (d.contact[i] for i in range(d.ncon))
                     if floor not in (c.geom1, c.geom2) and c.dist < 0]
    assert not self_contacts
    # self-collision is on: a thigh and an arm are a pair MuJoCo checks (not ancestors)
    thigh = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "right_thigh")
    hand = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "right_hand")
    assert m.geom_contype[thigh] & m.geom_conaffinity[hand]
    # but never a link and its ancestor (PyBullet's EXCLUDE_ALL_PARENTS)
    pelvis = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "pelvis")
    torso = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "torso")
    excluded = {(int(m.exclude_signature[i]) >> 16, int(m.exclude_signature[i]) & 0xFFFF) for i in range(m.nexclude)}
    assert (torso, pelvis) in excluded or (pelvis, torso) in excluded


@pytest.mark.parametrize("name", ROBOTS)
def test_standing_still_from_a_noiseless_reset_does_not_sink_into_the_floor(name):
    env = T.load(name, seed=0, init_noise=0.0, action_noise=0.0)
    env.reset()
    n = env.action_spec().shape[0]
    worst = 0.0
    for _ in range(60):
        env.step(np.zeros(n))
        d = env.physics.data
        worst = min([worst] + [d.contact[i].dist for i in range(d.ncon)])
    assert worst > -0.02, f"penetration of {-worst} m while settling"


def test_a_model_whose_timestep_is_not_the_control_step_over_the_substeps_is_refused():
    from mjvar.tasks import robots
    spec = T.get_spec("hopper")
    model = mujoco.MjModel.from_xml_path(str(spec.xml_path))
    robots.RobotLayout(spec, model)                    # the model as shipped: 4 x 0.004125 s
    model.opt.timestep = 0.005
    with pytest.raises(ValueError, match=r"hopper.xml: timestep 0.005 s x 4 substeps is not the control step "
                                         r"CONTROL_DT = 0.0165 s"):
        robots.RobotLayout(spec, model)
