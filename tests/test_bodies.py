"""Body and surface variations (noise.friction / mass / strength / length): the
dm_control task and the population evaluator run the same varied episodes, an episode
replays from its seed, nothing leaks from one episode into the next, and each kind
changes the model as documented (mjvar.tasks.bodies)."""
import copy
import dataclasses

import mujoco
import numpy as np
import pytest

import mjvar.tasks as T
from mjvar.evaluation.evaluator import PopulationEvaluator
from mjvar.tasks import bodies
from mjvar.variations import BODY_KINDS, EpisodeDraws, NoiseConfig, body_units, draw_episode_noise
from tests.test_evaluator import MAX_STEPS, controllers, env_episode

BASE = NoiseConfig(init=0.1, action=0.05)


def varied(**kw):
    return dataclasses.replace(BASE, **kw)


def model_arrays(model):
    return {k: getattr(model, k).copy() for k in dir(model)
            if not k.startswith("_") and isinstance(getattr(model, k, None), np.ndarray)}


def assert_models_equal(a, b):
    A, B = model_arrays(a), model_arrays(b)
    assert A.keys() == B.keys()
    diff = [k for k in A if not np.array_equal(A[k], B[k], equal_nan=True)]
    assert diff == []


def evaluate(name, noise, seeds, reward="ea", pop=4, seed=1, workers=1, progress=0.0, ev=None, override=None):
    """The evaluator's episodes of `seeds` (a new evaluator built with `noise`, or `ev`
    evaluating under `override`)."""
    spec, policy, params, normalizer = controllers(name, pop, seed=seed)
    ev = ev or PopulationEvaluator(spec, reward, noise, policy, workers=workers, max_steps=MAX_STEPS)
    return ev.evaluate(params, normalizer, seeds, progress=progress, noise=override), ev


def env_returns(name, noise, seeds, reward="ea", pop=4, seed=1, env=None, progress=0.0):
    spec, policy, params, normalizer = controllers(name, pop, seed=seed)
    env = env or T.load(name, reward=reward, noise=noise)
    env.task.progress = progress
    ref = [env_episode(env, policy, params, normalizer, i, seeds[i]) for i in range(pop)]
    return np.array([r[0] for r in ref]), np.array([r[1] for r in ref]), env


# ---- the evaluator equals the dm_control task under every kind -----------------------------

CASES = [("hopper", varied(friction=0.5)), ("hopper", varied(mass=0.5)), ("hopper", varied(strength=0.5)),
         ("hopper", varied(length=0.3)),
         ("walker2d", varied(friction=0.3, mass=0.3, strength=0.3, length=0.2)),
         ("halfcheetah", varied(mass=0.3, strength=0.3, body_scope="global")),
         ("ant", varied(friction=0.3, mass=0.2, strength=0.2, body_dist="gaussian")),
         ("humanoid", varied(friction=0.2, mass=0.2, strength=0.2, length=0.1))]


@pytest.mark.parametrize("name,noise", CASES,
                         ids=[f"{n}-" + "-".join(k for k in BODY_KINDS if getattr(c, k)) for n, c in CASES])
def test_varied_episodes_of_the_evaluator_equal_the_dm_control_environments(name, noise):
    seeds = np.random.default_rng(2).integers(0, 2**31 - 1, 4)
    res, _ = evaluate(name, noise, seeds)
    ret, length, _ = env_returns(name, noise, seeds)
    np.testing.assert_array_equal(res.lengths[:, 0], length)
    np.testing.assert_allclose(res.returns[:, 0], ret, rtol=1e-6, atol=1e-9)
    # and the variation acts: the same episodes without it differ (friction: but one that
    # falls before its foot meets the floor)
    plain, _ = evaluate(name, BASE, seeds)
    assert (plain.returns != res.returns).sum() >= 3


def test_a_scheduled_body_kind_follows_the_training_progress_like_the_environment():
    noise = varied(mass=0.0, schedule="inc_generation", action_max=0.6, scheduled="mass")
    seeds = np.arange(200, 204)
    out = {}
    for progress in (0.0, 0.8):
        res, ev = evaluate("hopper", noise, seeds, progress=progress)
        ret, length, _ = env_returns("hopper", noise, seeds, progress=progress)
        np.testing.assert_array_equal(res.lengths[:, 0], length)
        np.testing.assert_allclose(res.returns[:, 0], ret, rtol=1e-6, atol=1e-9)
        out[progress] = res.returns
        # at progress 0 the mass amplitude is 0: the nominal bodies; at 0.8 it is 0.48
        assert all(m is None for m in ev._models) == (progress == 0.0)
    assert np.all(out[0.8] != out[0.0])


# ---- replay and leaks -------------------------------------------------------------------------

ALL = varied(friction=0.4, mass=0.4, strength=0.4, length=0.3)


def test_an_episode_replays_from_its_seed_in_the_task_and_in_the_evaluator():
    seeds = np.array([11, 12, 11, 12])
    res, _ = evaluate("hopper", ALL, seeds, pop=4)
    ret, length, env = env_returns("hopper", ALL, seeds, pop=4)
    again, _, _ = env_returns("hopper", ALL, seeds, pop=4, env=env)
    np.testing.assert_array_equal(ret, again)
    res2, _ = evaluate("hopper", ALL, seeds, pop=4)
    np.testing.assert_array_equal(res.returns, res2.returns)


def test_an_episode_after_varied_ones_equals_a_fresh_one_in_the_evaluator():
    seeds = np.arange(300, 304)
    # one slot (one thread, episodes one after another) reused by varied episodes, then
    # the same evaluator with the nominal bodies and with other variations
    res, ev = evaluate("hopper", ALL, np.arange(10, 14))
    nominal, _ = evaluate("hopper", BASE, seeds, ev=ev, override=BASE)
    fresh, _ = evaluate("hopper", BASE, seeds)
    np.testing.assert_array_equal(nominal.returns, fresh.returns)
    other = varied(mass=0.3)
    after, _ = evaluate("hopper", ALL, seeds, ev=ev, override=other)
    alone, _ = evaluate("hopper", other, seeds)
    np.testing.assert_array_equal(after.returns, alone.returns)
    assert_models_equal(ev.model, mujoco.MjModel.from_xml_path(str(T.get_spec("hopper").xml_path)))


def test_an_episode_after_varied_ones_equals_a_fresh_one_in_the_task():
    seeds = np.arange(300, 304)
    _, _, env = env_returns("hopper", ALL, np.arange(10, 14))
    env.task.noise = BASE
    ret, length, _ = env_returns("hopper", BASE, seeds, env=env)
    fresh_ret, fresh_len, fresh = env_returns("hopper", BASE, seeds)
    np.testing.assert_array_equal(ret, fresh_ret)
    assert_models_equal(env.physics.model.ptr, fresh.physics.model.ptr)


def test_restore_covers_everything_mj_setconst_and_the_kinds_change():
    spec = T.get_spec("humanoid")
    nominal = mujoco.MjModel.from_xml_path(str(spec.xml_path))
    bv = bodies.BodyVariation(nominal, spec.xml_path)
    model = copy.copy(nominal)
    data = mujoco.MjData(model)
    bv.apply(model, data, factors_of(bv, ALL, 5))
    before = model_arrays(nominal)
    changed = [k for k, v in model_arrays(model).items() if not np.array_equal(v, before[k], equal_nan=True)]
    assert set(changed) <= set(bodies.FIELDS)
    assert {"geom_friction", "body_mass", "actuator_gear", "geom_size", "body_invweight0"} <= set(changed)
    bv.restore(model)
    assert_models_equal(model, nominal)


# ---- what each kind does to the model ----------------------------------------------------------

def factors_of(bv, noise, seed, progress=0.0):
    """An episode's factors, drawn as the task and the evaluator draw them."""
    units = EpisodeDraws(seed, len(bv.nominal["actuator_gear"]), noise.init_dist, bv.plan(noise)).body_units
    return bv.factors(noise, units, progress)


def applied(name, noise, seed=3):
    spec = T.get_spec(name)
    nominal = mujoco.MjModel.from_xml_path(str(spec.xml_path))
    bv = bodies.BodyVariation(nominal, spec.xml_path)
    model = copy.copy(nominal)
    factors = factors_of(bv, noise, seed)
    bv.apply(model, mujoco.MjData(model), factors)
    return nominal, model, bv, factors


def test_friction_scales_each_parts_contact_with_the_floor_by_its_factor():
    nominal, model, bv, f = applied("hopper", varied(friction=0.5))
    np.testing.assert_allclose(model.geom_friction[bv.robot_geoms], nominal.geom_friction[bv.robot_geoms]
                               * f["friction"][:, None])
    # MuJoCo's contact takes the larger coefficient: the floor's is at most each part's
    floor = model.geom_friction[bv.floor_geoms[0]]
    assert np.all(floor <= model.geom_friction[bv.robot_geoms] + 1e-15)
    np.testing.assert_allclose(floor, nominal.geom_friction[bv.floor_geoms[0]] * f["friction"].min())


def test_mass_scales_masses_and_inertias_together_and_strength_the_gears():
    nominal, model, bv, f = applied("ant", varied(mass=0.5, strength=0.5))
    np.testing.assert_allclose(model.body_mass[1:], nominal.body_mass[1:] * f["mass"])
    np.testing.assert_allclose(model.body_inertia[1:], nominal.body_inertia[1:] * f["mass"][:, None])
    np.testing.assert_allclose(model.body_subtreemass[0], model.body_mass.sum())
    np.testing.assert_allclose(model.actuator_gear[:, 0], nominal.actuator_gear[:, 0] * f["strength"])


def test_global_scope_draws_one_factor_per_kind_part_scope_one_per_part():
    _, _, _, f = applied("walker2d", varied(mass=0.5, strength=0.5, body_scope="global"))
    assert len(np.unique(f["mass"])) == 1 and len(np.unique(f["strength"])) == 1
    _, _, _, f = applied("walker2d", varied(mass=0.5, strength=0.5))
    assert len(np.unique(f["mass"])) == len(f["mass"]) > 1


@pytest.mark.parametrize("dist", ["uniform", "gaussian"])
def test_factors_follow_the_documented_distribution(dist):
    a = 0.2
    counts = {"friction": 1, "mass": 50, "strength": 1, "length": 1}
    u = np.concatenate([body_units(s, counts, dist, "part")["mass"] for s in range(400)])
    factors = 1 + a * u
    if dist == "uniform":
        assert factors.min() >= 1 - a and factors.max() <= 1 + a
        assert abs(factors.std() - a / np.sqrt(3)) < 0.01
    else:
        assert factors.min() >= 1 - 3 * a and factors.max() <= 1 + 3 * a
        assert abs(factors.std() - a) < 0.01
    assert abs(factors.mean() - 1) < 0.01


def test_length_scales_limbs_keeps_the_lowest_point_and_follows_with_mass():
    nominal, model, bv, f = applied("hopper", varied(length=0.3))
    units = body_units((f["length"][3], bodies.LENGTH_STREAM), bv.counts, "uniform", "part")["length"]
    factors = 1 + 0.3 * units
    limb_geoms = [np.flatnonzero(nominal.geom_bodyid == b)[0] for b in bv.limbs]
    # capsule half-lengths and the children's positions follow each limb's factor, radii stay
    np.testing.assert_allclose(model.geom_size[limb_geoms, 1], nominal.geom_size[limb_geoms, 1] * factors)
    np.testing.assert_array_equal(model.geom_size[limb_geoms, 0], nominal.geom_size[limb_geoms, 0])
    # longer limbs are heavier (density kept)
    assert np.all(np.sign(model.body_mass[bv.limbs] - nominal.body_mass[bv.limbs]) == np.sign(factors - 1))
    low = [bodies._lowest_point(m) for m in (nominal, model)]
    assert abs(low[0] - low[1]) < 1e-9


def test_body_draws_come_after_the_posture_noise_and_are_the_same_whichever_kinds_are_on():
    off = draw_episode_noise([7, 8], 3, "uniform")
    counts = {"friction": 4, "mass": 4, "strength": 3, "length": 3}
    on = draw_episode_noise([7, 8], 3, "uniform", body=(counts, "uniform", "part"))
    np.testing.assert_array_equal(off.init_unit, on.init_unit)   # the posture noise comes first
    assert off.body_units is None or off.body_units == [None, None]
    spec = T.get_spec("hopper")
    bv = bodies.BodyVariation(mujoco.MjModel.from_xml_path(str(spec.xml_path)), spec.xml_path)
    a, b = factors_of(bv, varied(mass=0.3), 7), factors_of(bv, varied(mass=0.3, strength=0.2), 7)
    np.testing.assert_array_equal(a["mass"], b["mass"])
    assert bv.factors(BASE, None) == {}


def test_an_episodes_setup_restores_only_what_the_previous_one_changed_and_equals_a_full_restore():
    nominal, model, bv, f = applied("hopper", ALL)
    changed = bv.apply(model, mujoco.MjData(model), f)
    assert set(changed) == set(bodies.FIELDS)
    other = copy.copy(nominal)
    g = factors_of(bv, varied(strength=0.3), 9)
    bv.apply(model, mujoco.MjData(model), g, changed)
    bv.apply(other, mujoco.MjData(other), g)
    assert_models_equal(model, other)


def test_variations_off_use_the_nominal_model_untouched():
    res, ev = evaluate("hopper", BASE, np.arange(4))
    assert all(m is None for m in ev._models)
    assert ev.bodies.plan(BASE) is None


def test_a_copied_environment_restores_the_nominal_body_from_the_file_not_from_its_model():
    """A copy made mid-episode holds a varied model: its next nominal episode is still the
    nominal body's (the nominal values come from a fresh compile of the robot's file)."""
    _, _, env = env_returns("hopper", ALL, np.arange(10, 14))
    twin = copy.deepcopy(env)
    nominal = mujoco.MjModel.from_xml_path(str(T.get_spec("hopper").xml_path))
    assert not np.array_equal(twin.physics.model.ptr.body_mass, nominal.body_mass)   # the copy is varied
    twin.task.noise = BASE
    seeds = np.arange(300, 304)
    ret, _, _ = env_returns("hopper", BASE, seeds, env=twin)
    fresh_ret, _, fresh = env_returns("hopper", BASE, seeds)
    np.testing.assert_array_equal(ret, fresh_ret)
    assert_models_equal(twin.physics.model.ptr, fresh.physics.model.ptr)


def test_varied_results_do_not_depend_on_the_threads_or_the_batch():
    seeds = np.arange(40, 48)
    one, _ = evaluate("walker2d", ALL, seeds, pop=8, workers=1)
    two, _ = evaluate("walker2d", ALL, seeds, pop=8, workers=2)
    np.testing.assert_array_equal(one.returns, two.returns)
    # each episode alone (a fresh evaluator, one row) is the same episode as in the batch
    spec, policy, params, normalizer = controllers("walker2d", 8, seed=1)
    ev = PopulationEvaluator(spec, "ea", ALL, policy, workers=1, max_steps=MAX_STEPS)
    alone = [ev.evaluate(params[i:i + 1], normalizer, seeds[i:i + 1]).returns[0, 0] for i in (0, 5)]
    np.testing.assert_array_equal(alone, one.returns[[0, 5], 0])
