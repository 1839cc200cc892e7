"""The population evaluator: the same episodes as the dm_control tasks, run many at once.

Every promise here is checked against an independent reference: the dm_control
environment of `mjvar.tasks`, driven one episode at a time with the episode seed forced
through `env.task.next_episode_seed`, or the evaluator itself on a smaller batch.
"""
import numpy as np
import pytest

import mjvar.tasks as T
from mjvar import rewards as R
from mjvar.evaluation.evaluator import PopulationEvaluator
from mjvar.policy import MLPPolicy, Normalizer
from mjvar.variations import NoiseConfig

ROBOTS = list(T.ROBOTS)   # the registry's paper robots (mjvar.tasks.registry)
FALLING = ["hopper", "walker2d", "humanoid"]  # fall within 1000 steps under random control
HIDDEN = 8
MAX_STEPS = 200  # evaluator cap and env-loop cap: keeps every episode short
NOISE = NoiseConfig(init=0.1, action=0.05)


def controllers(name, pop, seed=0, output_scale=80.0, hidden=HIDDEN):
    """A policy, `pop` random controllers that move (output layer scaled up from normc's
    0.01 so actions are O(1) and robots move and fall differently) and a non-trivial
    normaliser (mean and std away from 0 and 1)."""
    spec = T.get_spec(name)
    policy = MLPPolicy(spec.obs_size, spec.act_size, hidden)
    rng = np.random.default_rng(seed)
    params = np.stack([policy.init_params(rng) for _ in range(pop)])
    w2 = slice(spec.obs_size * hidden + hidden, spec.obs_size * hidden + hidden + hidden * spec.act_size)
    params[:, w2] *= output_scale
    params[:, -spec.act_size:] = rng.normal(0.0, 0.2, (pop, spec.act_size))  # b2 != 0
    normalizer = Normalizer(spec.obs_size)
    normalizer.update(rng.normal(0.3, 0.7, (64, spec.obs_size)))
    assert np.all(normalizer.std > 0.1) and np.all(np.abs(normalizer.mean) > 0)
    return spec, policy, params, normalizer


def env_episode(env, policy, params, normalizer, i, seed, cap=MAX_STEPS):
    """Return, length and observations of individual i's dm_control episode with `seed`."""
    weights = policy.unflatten(params)
    env.task.next_episode_seed = int(seed)
    ts = env.reset()
    assert env.task.episode_seed == int(seed)
    ret, n, obs = 0.0, 0, []
    while not ts.last() and n < cap:
        o = ts.observation["observations"]
        obs.append(o)
        action = policy.act(weights, normalizer(o[None]), rows=np.array([i]))[0]
        ts = env.step(action)
        ret += ts.reward
        n += 1
    return ret, n, np.array(obs)


def load_env(name, reward, noise, weights=R.RewardWeights()):
    return T.load(name, reward=reward, init_noise=noise.init, init_dist=noise.init_dist,
                  action_noise=noise.action, schedule=noise.schedule, action_max=noise.action_max,
                  reward_alive=weights.alive, reward_stall=weights.stall)


def sorted_rows(a):
    return a[np.lexsort(a.T[::-1])]


# ---- exactness against dm_control -----------------------------------------------------------

EXACT_CASES = [(name, reward, NOISE) for name in ROBOTS for reward in ("ea", "rl")] + [
    ("hopper", "ea", NoiseConfig(init=0.1, action=0.05, schedule="inc_episode", action_max=0.5)),
    ("ant", "rl", NoiseConfig(init=0.1, action=0.05, schedule="inc_episode", action_max=0.5)),
    ("walker2d", "rl", NoiseConfig(init=0.1, init_dist="gaussian", action=0.05)),
    ("humanoid", "ea", NoiseConfig(init=0.1, init_dist="gaussian", action=0.05)),
]


@pytest.mark.parametrize("name,reward,noise", EXACT_CASES,
                         ids=[f"{n}-{r}-{c.schedule}-{c.init_dist}" for n, r, c in EXACT_CASES])
def test_returns_and_lengths_equal_the_dm_control_environment_per_episode(name, reward, noise):
    _check_equals_dm_control(name, reward, noise)


# reward.alive / reward.stall: R-EA's where it has the terms, R-RL's on any robot
WEIGHTED_CASES = [("humanoid", "ea", R.RewardWeights(alive=1.0, stall=0.0)),   # the authors' code
                  ("ant", "ea", R.RewardWeights(alive=0.5, stall=0.2)),
                  ("hopper", "rl", R.RewardWeights(alive=2.0)),
                  ("humanoid", "rl", R.RewardWeights(stall=0.0))]


@pytest.mark.parametrize("name,reward,weights", WEIGHTED_CASES,
                         ids=[f"{n}-{r}-{w.alive}-{w.stall}" for n, r, w in WEIGHTED_CASES])
def test_reward_weights_give_the_dm_control_environments_returns_with_the_same_weights(name, reward, weights):
    res = _check_equals_dm_control(name, reward, NOISE, weights)
    plain = _check_equals_dm_control(name, reward, NOISE)
    # the weights change every return and no episode's course (the reward does not act)
    assert np.all(res.returns != plain.returns)
    np.testing.assert_array_equal(res.lengths, plain.lengths)


def _check_equals_dm_control(name, reward, noise, weights=R.RewardWeights()):
    pop = 4
    spec, policy, params, normalizer = controllers(name, pop, seed=1)
    seeds = np.random.default_rng(2).integers(0, 2**31 - 1, pop)
    ev = PopulationEvaluator(spec, reward, noise, policy, workers=1, max_steps=MAX_STEPS, weights=weights)
    res = ev.evaluate(params, normalizer, seeds, record_obs=True)
    assert res.returns.shape == res.lengths.shape == res.diverged.shape == (pop, 1)

    env = load_env(name, reward, noise, weights)
    ref = [env_episode(env, policy, params, normalizer, i, seeds[i]) for i in range(pop)]
    ref_ret = np.array([r[0] for r in ref])
    ref_len = np.array([r[1] for r in ref])

    np.testing.assert_array_equal(res.lengths[:, 0], ref_len)
    np.testing.assert_allclose(res.returns[:, 0], ref_ret, rtol=1e-6, atol=1e-9)
    assert not res.diverged.any()
    # the controllers really differ: no two individuals earn the same return
    assert len(np.unique(res.returns)) == pop
    # the recorded raw observations are the ones the environment showed the controller
    np.testing.assert_array_equal(sorted_rows(res.observations), sorted_rows(np.concatenate([r[2] for r in ref])))
    return res


def test_inc_generation_follows_the_training_progress_like_the_environment():
    noise = NoiseConfig(init=0.1, action=0.01, schedule="inc_generation", action_max=0.5)
    spec, policy, params, normalizer = controllers("hopper", 4, seed=14)
    seeds = np.arange(100, 104)
    ev = PopulationEvaluator(spec, "rl", noise, policy, workers=1, max_steps=MAX_STEPS)
    env = load_env("hopper", "rl", noise)
    results = {}
    for progress in (0.0, 0.6):
        res = ev.evaluate(params, normalizer, seeds, progress=progress)
        env.task.progress = progress
        ref = [env_episode(env, policy, params, normalizer, i, seeds[i]) for i in range(4)]
        np.testing.assert_array_equal(res.lengths[:, 0], [r[1] for r in ref])
        np.testing.assert_allclose(res.returns[:, 0], [r[0] for r in ref], rtol=1e-6, atol=1e-9)
        results[progress] = res.returns
    assert np.all(results[0.0] != results[0.6])  # sigma 0.01 vs 0.3: different episodes


def test_a_noise_override_equals_an_evaluator_built_with_that_noise():
    other = NoiseConfig(init=0.03, init_dist="gaussian", action=0.3)
    spec, policy, params, normalizer = controllers("ant", 4, seed=15)
    seeds = np.arange(4)
    a = PopulationEvaluator(spec, "ea", NOISE, policy, workers=1, max_steps=MAX_STEPS).evaluate(
        params, normalizer, seeds, noise=other)
    b = PopulationEvaluator(spec, "ea", other, policy, workers=1, max_steps=MAX_STEPS).evaluate(
        params, normalizer, seeds)
    np.testing.assert_array_equal(a.returns, b.returns)
    np.testing.assert_array_equal(a.lengths, b.lengths)


# ---- determinism and batching ------------------------------------------------------------------

def test_same_seeds_give_identical_results_and_different_seeds_different_ones():
    spec, policy, params, normalizer = controllers("ant", 4, seed=3)
    seeds = np.array([11, 22, 33, 44])
    ev = PopulationEvaluator(spec, "ea", NOISE, policy, workers=1, max_steps=MAX_STEPS)
    a = ev.evaluate(params, normalizer, seeds)
    b = ev.evaluate(params, normalizer, seeds)  # the same (persistent) batch, reused
    c = PopulationEvaluator(spec, "ea", NOISE, policy, workers=1, max_steps=MAX_STEPS).evaluate(
        params, normalizer, seeds)              # a fresh evaluator
    for other in (b, c):
        np.testing.assert_array_equal(a.returns, other.returns)
        np.testing.assert_array_equal(a.lengths, other.lengths)
        np.testing.assert_array_equal(a.diverged, other.diverged)
    d = ev.evaluate(params, normalizer, seeds + 1000)
    assert np.all(d.returns != a.returns)


def test_results_do_not_depend_on_the_number_of_worker_threads():
    spec, policy, params, normalizer = controllers("walker2d", 6, seed=4)
    seeds = np.random.default_rng(5).integers(0, 2**31 - 1, (6, 2))
    results = [PopulationEvaluator(spec, "rl", NOISE, policy, workers=w, max_steps=MAX_STEPS)
               .evaluate(params, normalizer, seeds, record_obs=True) for w in (1, 2)]
    one, two = results
    np.testing.assert_array_equal(one.returns, two.returns)
    np.testing.assert_array_equal(one.lengths, two.lengths)
    np.testing.assert_array_equal(one.diverged, two.diverged)
    np.testing.assert_array_equal(one.observations, two.observations)


@pytest.mark.parametrize("block", [1, 7, 1000])
def test_results_do_not_depend_on_how_episodes_are_cut_into_blocks(monkeypatch, block):
    import mjvar.evaluation.evaluator as E
    spec, policy, params, normalizer = controllers("ant", 5, seed=12)
    seeds = np.random.default_rng(13).integers(0, 2**31 - 1, (5, 2))
    ref = PopulationEvaluator(spec, "ea", NOISE, policy, workers=2, max_steps=MAX_STEPS).evaluate(
        params, normalizer, seeds, record_obs=True)
    assert len(np.unique(ref.lengths)) > 1 and ref.lengths.max() > 50
    monkeypatch.setattr(E, "_BLOCK", block)
    res = PopulationEvaluator(spec, "ea", NOISE, policy, workers=2, max_steps=MAX_STEPS).evaluate(
        params, normalizer, seeds, record_obs=True)
    np.testing.assert_array_equal(res.returns, ref.returns)
    np.testing.assert_array_equal(res.lengths, ref.lengths)
    np.testing.assert_array_equal(res.observations, ref.observations)


@pytest.mark.parametrize("name", ["hopper", "ant"])
def test_k_episodes_per_individual_equal_each_seed_evaluated_alone(name):
    pop, k = 3, 3
    spec, policy, params, normalizer = controllers(name, pop, seed=6)
    seeds = np.random.default_rng(7).integers(0, 2**31 - 1, (pop, k))
    ev = PopulationEvaluator(spec, "ea", NOISE, policy, workers=1, max_steps=MAX_STEPS)
    res = ev.evaluate(params, normalizer, seeds)
    assert res.returns.shape == res.lengths.shape == (pop, k)
    alone = PopulationEvaluator(spec, "ea", NOISE, policy, workers=1, max_steps=MAX_STEPS)
    for i in range(pop):
        for j in range(k):
            r = alone.evaluate(params[i:i + 1], normalizer, np.array([[seeds[i, j]]]))
            assert r.returns.shape == (1, 1)
            assert r.returns[0, 0] == res.returns[i, j], (i, j)
            assert r.lengths[0, 0] == res.lengths[i, j], (i, j)
    np.testing.assert_array_equal(res.fitness, res.returns.mean(axis=1))
    # the episodes of one individual differ (different seeds), so the mean is a real mean
    assert all(len(np.unique(res.returns[i])) == k for i in range(pop))


def test_one_dimensional_seeds_mean_one_episode_each():
    spec, policy, params, normalizer = controllers("hopper", 4, seed=8)
    ev = PopulationEvaluator(spec, "ea", NOISE, policy, workers=1, max_steps=MAX_STEPS)
    a = ev.evaluate(params, normalizer, np.arange(4))
    b = ev.evaluate(params, normalizer, np.arange(4)[:, None])
    np.testing.assert_array_equal(a.returns, b.returns)
    with pytest.raises(ValueError):
        ev.evaluate(params, normalizer, np.arange(3))


# ---- recorded observations and finished episodes --------------------------------------------

@pytest.mark.parametrize("name,reward", [("hopper", "ea"), ("halfcheetah", "rl"), ("ant", "ea")])
def test_record_obs_gives_one_raw_row_per_step_taken(name, reward):
    spec, policy, params, normalizer = controllers(name, 4, seed=9)
    ev = PopulationEvaluator(spec, reward, NOISE, policy, workers=1, max_steps=MAX_STEPS)
    res = ev.evaluate(params, normalizer, np.arange(8).reshape(4, 2), record_obs=True)
    assert res.observations.shape == (res.lengths.sum(), spec.obs_size)
    assert res.steps == res.lengths.sum()
    assert np.all(np.isfinite(res.observations))
    assert np.abs(res.observations).max() <= 5.0  # raw (clipped) observations, not normalised
    assert ev.evaluate(params, normalizer, np.arange(8).reshape(4, 2)).observations is None


@pytest.mark.parametrize("name", FALLING)
def test_finished_episodes_leave_the_batch(name):
    spec, policy, params, normalizer = controllers(name, 6, seed=10)
    ev = PopulationEvaluator(spec, "ea", NOISE, policy, workers=1)  # full 1000-step episodes
    res = ev.evaluate(params, normalizer, np.arange(6), record_obs=True)
    assert np.all(res.lengths < ev.max_steps)  # every robot fell before the time limit
    assert len(np.unique(res.lengths)) > 1     # ... at different times
    # nothing was stepped (or recorded) after an episode ended
    assert res.observations.shape[0] == res.lengths.sum() == res.steps
    assert not res.diverged.any()


def test_halfcheetah_rl_never_ends_early():
    spec, policy, params, normalizer = controllers("halfcheetah", 4, seed=11)
    ev = PopulationEvaluator(spec, "rl", NOISE, policy, workers=1, max_steps=MAX_STEPS)
    res = ev.evaluate(params, normalizer, np.arange(4))
    np.testing.assert_array_equal(res.lengths, MAX_STEPS)


# ---- divergence ------------------------------------------------------------------------------

def _diverging(name, how, pop=3):
    """An evaluator and controllers whose every episode diverges in its first step.

    gravity_z / gravity_x: a 1e12 m/s^2 gravity makes qacc huge on the first substep
    (MuJoCo warns mjWARN_BADQACC at the first bad DOF: a z DOF for gravity_z, DOF 0 (the
    root x) for gravity_x, and auto-resets the state); nan_ctrl_last / nan_ctrl_first: a
    NaN output bias on the last / first actuator (mjWARN_BADCTRL at that actuator).
    """
    spec, policy, params, normalizer = controllers(name, pop, seed=12, output_scale=1.0)
    ev = PopulationEvaluator(spec, "ea", NOISE, policy, workers=1, max_steps=50)
    if how == "gravity_z":
        ev.model.opt.gravity[:] = (0.0, 0.0, -1e12)
    elif how == "gravity_x":
        ev.model.opt.gravity[:] = (1e12, 0.0, 0.0)
    elif how == "nan_ctrl_last":
        params[:, -1] = np.nan
    elif how == "nan_ctrl_first":
        params[:, -spec.act_size] = np.nan
    elif how == "runaway_x":
        # no MuJoCo warning, but ~1600 m/s after one step: runaway physics, not locomotion
        ev.model.opt.gravity[:] = (1e5, 0.0, -9.81)
    return ev, params, normalizer


HOWS = ["gravity_z", "nan_ctrl_last", "gravity_x", "nan_ctrl_first", "runaway_x"]


@pytest.mark.parametrize("how", HOWS)
@pytest.mark.parametrize("name", ROBOTS)
def test_a_divergence_never_yields_a_nan_fitness(name, how):
    ev, params, normalizer = _diverging(name, how)
    res = ev.evaluate(params, normalizer, np.arange(3), record_obs=True)
    assert np.all(np.isfinite(res.returns)) and np.all(np.isfinite(res.fitness))
    assert np.all(np.isfinite(res.observations))


# gravity_x and nan_ctrl_first (on hopper, walker2d, halfcheetah, whose R-EA has no action
# term, so the NaN action never reaches the reward) are visible only as a MuJoCo warning at
# DOF/actuator 0: they catch a detector that reads mjWarningStat.lastinfo ([..., 0], the
# index of the offending DOF, 0 here) instead of .number ([..., 1]), as 45af247 did.
@pytest.mark.parametrize("how", HOWS)
@pytest.mark.parametrize("name", ROBOTS)
def test_a_divergence_is_counted_in_diverged_and_ends_the_episode(name, how):
    ev, params, normalizer = _diverging(name, how)
    res = ev.evaluate(params, normalizer, np.arange(3))
    assert res.diverged.all()
    np.testing.assert_array_equal(res.lengths, 1)  # stopped at the step that diverged
    assert np.all(np.isfinite(res.fitness))
    # a diverged episode keeps what it had earned before the divergence: nothing here
    np.testing.assert_array_equal(res.returns, 0.0)


def test_a_divergence_leaves_the_other_episodes_of_the_batch_untouched():
    spec, policy, params, normalizer = controllers("ant", 4, seed=13)
    seeds = np.arange(4)
    ev = PopulationEvaluator(spec, "rl", NOISE, policy, workers=1, max_steps=MAX_STEPS)
    clean = ev.evaluate(params, normalizer, seeds)
    bad = params.copy()
    bad[1, -1] = np.nan  # individual 1 diverges at its first step
    res = ev.evaluate(bad, normalizer, seeds)
    np.testing.assert_array_equal(res.diverged[:, 0], [False, True, False, False])
    keep = [0, 2, 3]
    np.testing.assert_array_equal(res.returns[keep], clean.returns[keep])
    np.testing.assert_array_equal(res.lengths[keep], clean.lengths[keep])


@pytest.mark.parametrize("k", [1, 2, 3])
def test_episodes_split_over_the_overlapping_groups_equal_each_individual_alone(k):
    """Large batches run as two alternating groups: each individual's episodes must not
    depend on that (nor on which episodes end first)."""
    spec, policy, params, normalizer = controllers("hopper", 20, seed=21)
    seeds = np.random.default_rng(22).integers(0, 2**31 - 1, size=(20, k))
    ev = PopulationEvaluator(spec, "rl", NOISE, policy, workers=2, max_steps=MAX_STEPS)
    together = ev.evaluate(params, normalizer, seeds, record_obs=True)
    for i in range(20):
        alone = ev.evaluate(params[i:i + 1], normalizer, seeds[i:i + 1])
        np.testing.assert_array_equal(together.returns[i], alone.returns[0])
        np.testing.assert_array_equal(together.lengths[i], alone.lengths[0])
    assert together.observations.shape[0] == together.steps
