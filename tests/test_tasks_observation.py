"""The observation: its layout, its names, and what each component means (docs/guide/tasks.md "Observation")."""
import mujoco
import numpy as np
import pytest

import mjvar.tasks as T
from conftest import floor_position
from mjvar.tasks import robots

ROBOTS = list(T.ROBOTS)   # the registry's paper robots (mjvar.tasks.registry)
PLANAR = ["hopper", "walker2d", "halfcheetah"]
FREE = ["ant", "humanoid"]
CONTACT_PARTS = {  # docs/guide/tasks.md "Observation": contact-tracked parts
    "hopper": {"foot"},
    "walker2d": {"foot", "foot_left"},
    "halfcheetah": {"ffoot", "fshin", "fthigh", "bfoot", "bshin", "bthigh"},
    "ant": {"front_left_foot", "front_right_foot", "left_back_foot", "right_back_foot"},
    "humanoid": {"right_foot", "left_foot"},
}


def quiet_env(name, **kw):
    kw.setdefault("init_noise", 0.0)
    kw.setdefault("action_noise", 0.0)
    return T.load(name, seed=0, **kw)


def obs_of(env, ts):
    return ts.observation["observations"]


def groups_now(physics, z0=0.0):
    """The observation groups of the physics' current state (after forward)."""
    q = physics.quantities()
    return {k: v[0] for k, v in robots.observe_groups(q, np.array([z0]), robots.angle_to_target(q)).items()}


def actuated(model):
    """(joint name, qpos address, dof address, lo, hi) of each actuated joint, actuator order."""
    out = []
    for a in range(model.nu):
        j = model.actuator_trnid[a, 0]
        out.append((mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j), model.jnt_qposadr[j],
                    model.jnt_dofadr[j], *model.jnt_range[j]))
    return out


def root_z_adr(model):
    if model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE:
        return model.jnt_qposadr[0] + 2
    return model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "rootz")]


def yaw_quat(psi):
    return np.array([np.cos(psi / 2), 0.0, 0.0, np.sin(psi / 2)])


def floor_contact_truth(physics, parts):
    """Whether each named body has a geom touching the floor, from MuJoCo's contact list."""
    m, d = physics.model.ptr, physics.data.ptr
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    bodies = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, p) for p in parts]
    touching = set()
    for i in range(d.ncon):
        c = d.contact[i]
        g1, g2 = c.geom1, c.geom2
        if g1 == floor:
            touching.add(m.geom_bodyid[g2])
        elif g2 == floor:
            touching.add(m.geom_bodyid[g1])
    return np.array([float(b in touching) for b in bodies])


# ---- layout and names -------------------------------------------------------------------

@pytest.mark.parametrize("name", ROBOTS)
def test_dict_observation_has_the_named_groups_whose_concatenation_is_the_flat_one(name):
    flat_env = T.load(name, seed=11, init_noise=0.1, action_noise=0.1)
    dict_env = T.load(name, seed=11, init_noise=0.1, action_noise=0.1, flat_observation=False)
    n = flat_env.action_spec().shape[0]
    rng = np.random.default_rng(0)
    tf, td = flat_env.reset(), dict_env.reset()
    assert list(td.observation) == list(robots.OBS_GROUPS)
    assert list(dict_env.observation_spec()) == list(robots.OBS_GROUPS)
    k = len(CONTACT_PARTS[name])
    sizes = {"height": 1, "heading": 2, "velocity": 3, "roll_pitch": 2, "joints": 2 * n, "contacts": k}
    assert {g: td.observation[g].shape for g in robots.OBS_GROUPS} == {g: (s,) for g, s in sizes.items()}
    for _ in range(30):
        cat = np.concatenate([td.observation[g] for g in robots.OBS_GROUPS])
        np.testing.assert_array_equal(cat, obs_of(flat_env, tf))
        if tf.last():
            break
        a = rng.uniform(-1, 1, n)
        tf, td = flat_env.step(a), dict_env.step(a)


@pytest.mark.parametrize("name", ROBOTS)
def test_observation_names_name_every_entry_once(name):
    spec = T.get_spec(name)
    names = T.observation_names(spec)
    assert len(names) == spec.obs_size == 8 + 2 * spec.act_size + len(CONTACT_PARTS[name])
    assert len(set(names)) == len(names)
    assert names[:8] == ["z_minus_z0", "sin_angle_to_target", "cos_angle_to_target", "vx", "vy", "vz",
                         "roll", "pitch"]
    assert set(names[-len(CONTACT_PARTS[name]):]) == {f"contact_{p}" for p in CONTACT_PARTS[name]}


@pytest.mark.parametrize("name", ROBOTS)
def test_contact_tracked_parts_are_the_ones_design_lists(name):
    assert set(T.get_spec(name).contact_parts) == CONTACT_PARTS[name]


# ---- height ------------------------------------------------------------------------------

@pytest.mark.parametrize("name", [r for r in ROBOTS if r != "humanoid"])
def test_height_is_zero_at_a_noiseless_reset(name):
    env = quiet_env(name)
    ts = env.reset()
    assert obs_of(env, ts)[0] == 0.0


def test_humanoid_height_is_torso_z_minus_pybullets_fixed_0_8():
    env = T.load("humanoid", seed=5, init_noise=0.1, action_noise=0.0)
    ts = env.reset()
    torso = env.physics.model.name2id("torso", "body")
    assert obs_of(env, ts)[0] == pytest.approx(env.physics.data.xpos[torso, 2] - 0.8, abs=1e-12)
    assert obs_of(env, ts)[0] == pytest.approx(0.6, abs=1e-9)   # PyBullet: 0.6 at reset


@pytest.mark.parametrize("name", ["hopper", "ant"])
def test_height_is_torso_z_minus_its_value_at_reset(name):
    env = T.load(name, seed=5, init_noise=0.1, action_noise=0.0)
    ts = env.reset()
    assert obs_of(env, ts)[0] == 0.0  # also with posture noise: z0 is the episode's own start
    torso = env.physics.model.name2id("torso", "body")
    z0 = env.physics.data.xpos[torso, 2]
    env.physics.data.qpos[root_z_adr(env.physics.model.ptr)] += 0.3  # lift into the air
    env.physics.forward()
    ts = env.step(np.zeros(env.action_spec().shape))
    z = env.physics.data.xpos[torso, 2]
    assert z - z0 > 0.25
    np.testing.assert_allclose(obs_of(env, ts)[0], z - z0, atol=1e-9)


# ---- heading -----------------------------------------------------------------------------

@pytest.mark.parametrize("name", FREE)
@pytest.mark.parametrize("psi,xy", [(0.7, (0.0, 0.0)), (-2.0, (3.0, 300.0)), (2.9, (-40.0, -800.0))])
def test_heading_sin_cos_follow_the_yaw_of_a_rotated_torso(name, psi, xy):
    env = quiet_env(name)
    env.reset()
    p = env.physics
    p.data.qpos[0:2] = xy
    p.data.qpos[3:7] = yaw_quat(psi)
    p.forward()
    # directly, through the batched functions
    parts = floor_position(p)
    angle = np.arctan2(0.0 - parts[1], 1000.0 - parts[0]) - psi
    g = groups_now(p)
    np.testing.assert_allclose(g["heading"], [np.sin(angle), np.cos(angle)], atol=1e-9)
    # and through the environment: one quiet step hardly turns the robot
    ts = env.step(np.zeros(env.action_spec().shape))
    parts = floor_position(p)
    angle = np.arctan2(0.0 - parts[1], 1000.0 - parts[0]) - psi
    np.testing.assert_allclose(obs_of(env, ts)[1:3], [np.sin(angle), np.cos(angle)], atol=2e-3)


@pytest.mark.parametrize("name", PLANAR)
def test_planar_robots_always_face_the_target(name):
    env = quiet_env(name)
    env.reset()
    p = env.physics
    p.named.data.qpos["rootx"] = 7.0
    p.named.data.qpos["rooty"] = 0.4
    p.forward()
    np.testing.assert_allclose(groups_now(p)["heading"], [0.0, 1.0], atol=1e-12)


# ---- velocity, roll, pitch ---------------------------------------------------------------

@pytest.mark.parametrize("name", FREE)
def test_velocity_is_0_3_times_torso_velocity_in_the_yaw_frame(name):
    env = quiet_env(name)
    env.reset()
    p = env.physics
    psi, v = 0.7, np.array([1.0, 0.5, -0.2])
    p.data.qpos[3:7] = yaw_quat(psi)
    p.data.qvel[:] = 0.0
    p.data.qvel[0:3] = v  # free joint: world-frame linear velocity of the torso
    p.forward()
    c, s = np.cos(psi), np.sin(psi)
    expected = 0.3 * np.array([c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]])
    np.testing.assert_allclose(groups_now(p)["velocity"], expected, atol=1e-9)


@pytest.mark.parametrize("name", PLANAR)
def test_planar_velocity_is_0_3_times_the_root_slide_velocities(name):
    env = quiet_env(name)
    env.reset()
    p = env.physics
    p.named.data.qvel["rootx"] = 1.5
    p.named.data.qvel["rootz"] = -0.5
    p.forward()
    np.testing.assert_allclose(groups_now(p)["velocity"], [0.45, 0.0, -0.15], atol=1e-9)


@pytest.mark.parametrize("name", FREE)
def test_roll_and_pitch_are_the_torso_rotations_about_x_and_y(name):
    env = quiet_env(name)
    env.reset()
    p = env.physics
    p.data.qpos[3:7] = [np.cos(0.2), np.sin(0.2), 0.0, 0.0]  # roll 0.4 about x
    p.forward()
    np.testing.assert_allclose(groups_now(p)["roll_pitch"], [0.4, 0.0], atol=1e-9)
    p.data.qpos[3:7] = [np.cos(-0.15), 0.0, np.sin(-0.15), 0.0]  # pitch -0.3 about y
    p.forward()
    np.testing.assert_allclose(groups_now(p)["roll_pitch"], [0.0, -0.3], atol=1e-9)


@pytest.mark.parametrize("name", PLANAR)
def test_planar_pitch_is_the_root_hinge_angle(name):
    env = quiet_env(name)
    env.reset()
    p = env.physics
    for angle in (0.3, -0.8):
        p.named.data.qpos["rooty"] = angle
        p.forward()
        np.testing.assert_allclose(groups_now(p)["roll_pitch"], [0.0, angle], atol=1e-9)


# ---- joints ------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ROBOTS)
def test_normalised_joint_position_is_minus_1_and_plus_1_at_the_limits(name):
    env = quiet_env(name)
    env.reset()
    p = env.physics
    m = p.model.ptr
    names = T.observation_names(T.get_spec(name))
    joints = actuated(m)
    assert len(joints) == env.action_spec().shape[0]
    for which, value in (("lo", -1.0), ("hi", 1.0), ("mid", 0.0)):
        for j, qadr, _, lo, hi in joints:
            p.data.qpos[qadr] = {"lo": lo, "hi": hi, "mid": 0.5 * (lo + hi)}[which]
        p.forward()
        g = groups_now(p)
        np.testing.assert_allclose(g["joints"][0::2], value, atol=1e-12)
        flat = robots.observe(p.quantities(), np.zeros(1), np.zeros(1))[0]
        for j, *_ in joints:
            assert flat[names.index(f"{j}_pos")] == pytest.approx(value, abs=1e-12)


@pytest.mark.parametrize("name", ROBOTS)
def test_joint_speed_entry_is_0_1_times_that_joints_velocity(name):
    env = quiet_env(name)
    env.reset()
    p = env.physics
    names = T.observation_names(T.get_spec(name))
    joints = actuated(p.model.ptr)
    speeds = np.linspace(-3.0, 4.0, len(joints))
    for (j, _, dadr, *_), v in zip(joints, speeds):
        p.data.qvel[dadr] = v
    p.forward()
    flat = robots.observe(p.quantities(), np.zeros(1), np.zeros(1))[0]
    for (j, *_), v in zip(joints, speeds):
        assert flat[names.index(f"{j}_speed")] == pytest.approx(0.1 * v, abs=1e-12)


# ---- contacts ----------------------------------------------------------------------------

@pytest.mark.parametrize("name", ROBOTS)
def test_contact_flags_turn_on_after_settling_on_the_floor_and_off_when_lifted(name):
    env = quiet_env(name)
    env.reset()
    n = env.action_spec().shape[0]
    # PyBullet's Ant drops onto its belly unless its motors hold the legs down
    action = np.full(n, 0.5) if name == "ant" else np.zeros(n)
    for _ in range(80):
        ts = env.step(action)
    flags = ts.observation["observations"][-len(CONTACT_PARTS[name]):]
    parts = T.get_spec(name).contact_parts
    np.testing.assert_array_equal(flags, floor_contact_truth(env.physics, parts))
    assert flags.sum() >= 1, "a robot lying on the floor touches it somewhere tracked"
    p = env.physics
    p.data.qpos[root_z_adr(p.model.ptr)] += 1.0
    p.data.qvel[:] = 0.0
    p.forward()
    ts = env.step(np.zeros(n))
    np.testing.assert_array_equal(ts.observation["observations"][-len(parts):], 0.0)


@pytest.mark.parametrize("name", ROBOTS)
def test_each_contact_flag_is_on_exactly_when_its_part_touches_the_floor(name):
    parts = T.get_spec(name).contact_parts
    k = len(parts)
    env = T.load(name, reward="rl", seed=2, init_noise=0.1, action_noise=0.0)
    rng = np.random.default_rng(2)
    n = env.action_spec().shape[0]
    ever_on, ever_off = np.zeros(k, bool), np.zeros(k, bool)
    ts = env.reset()
    for _ in range(400):
        if ts.last():
            ts = env.reset()
        ts = env.step(rng.uniform(-1, 1, n))
        flags = ts.observation["observations"][-k:]
        np.testing.assert_array_equal(flags, floor_contact_truth(env.physics, parts))
        ever_on |= flags > 0
        ever_off |= flags == 0
    # place each part on the floor: lower the whole robot until that part touches
    p = env.physics
    m, d = p.model.ptr, p.data.ptr
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    for i, part in enumerate(parts):
        env.reset()
        p.data.qpos[root_z_adr(m)] += 0.5
        p.forward()
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, part)
        gap = min(mujoco.mj_geomDistance(m, d, floor, g, 2.0, None)
                  for g in range(m.ngeom) if m.geom_bodyid[g] == b)
        p.data.qpos[root_z_adr(m)] -= gap + 1e-3
        p.forward()
        flags = p.contacts()
        np.testing.assert_array_equal(flags, floor_contact_truth(p, parts))
        assert flags[i] == 1.0, f"{part} placed on the floor is not flagged"
        ever_on[i] = True
    assert ever_on.all() and ever_off.all()
