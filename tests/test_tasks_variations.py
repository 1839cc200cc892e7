"""Morphological variations as the tasks apply them: initial posture and action noise."""
import mujoco
import numpy as np
import pytest

import mjvar.tasks as T

ROBOTS = list(T.ROBOTS)   # the registry's paper robots (mjvar.tasks.registry)
MAD_TO_STD = 1.0 / 0.6744897501960817  # std of a Gaussian = median(|x|) / 0.6745


def home_and_actuated(model):
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    home = model.key_qpos[key].copy()
    act = model.jnt_qposadr[model.actuator_trnid[:, 0]]
    rest = np.setdiff1d(np.arange(model.nq), act)
    return home, act, rest


def posture_offsets(name, v, dist, resets, seed):
    env = T.load(name, seed=seed, init_noise=v, init_dist=dist, action_noise=0.0)
    home, act, rest = home_and_actuated(env.physics.model.ptr)
    offsets = []
    for _ in range(resets):
        env.reset()
        qpos, qvel = env.physics.data.qpos, env.physics.data.qvel
        np.testing.assert_array_equal(qpos[rest], home[rest])  # root / free joint untouched
        np.testing.assert_array_equal(qvel, 0.0)               # velocities start at zero
        offsets.append(qpos[act] - home[act])
    return np.array(offsets)


# ---- initial posture ---------------------------------------------------------------------

@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("v", [0.1, 0.03])
def test_uniform_posture_noise_fills_plus_minus_v_on_actuated_joints_only(name, v):
    x = posture_offsets(name, v, "uniform", 300, seed=7)
    n = x.size
    assert np.abs(x).max() <= v + 1e-12
    # spreads right up to both bounds (P(max < 0.98 v) = 0.99^n is negligible)
    assert x.max() > 0.98 * v and x.min() < -0.98 * v
    # U(-v, v): mean 0, std v / sqrt(3); relative s.e. of the std is sqrt(0.2 / n)
    assert abs(x.mean()) < 5 * (v / np.sqrt(3)) / np.sqrt(n)
    assert x.std() == pytest.approx(v / np.sqrt(3), rel=5 * np.sqrt(0.2 / n))
    # every joint is varied, independently of the others
    assert (x.std(axis=0) > 0.4 * v).all()
    if x.shape[1] > 1:
        corr = np.corrcoef(x.T)[np.triu_indices(x.shape[1], 1)]
        assert np.abs(corr).max() < 5 / np.sqrt(len(x))


@pytest.mark.parametrize("name", ["hopper", "ant", "humanoid"])
@pytest.mark.parametrize("v", [0.1, 0.03])
def test_gaussian_posture_noise_has_std_v_on_actuated_joints_only(name, v):
    x = posture_offsets(name, v, "gaussian", 300, seed=8)
    n = x.size
    assert abs(x.mean()) < 5 * v / np.sqrt(n)
    assert x.std() == pytest.approx(v, rel=5 * np.sqrt(0.5 / n))
    # Gaussian, not uniform: about 31.7 % of the draws lie beyond one std
    beyond = (np.abs(x) > v).mean()
    p = 0.3173
    assert abs(beyond - p) < 5 * np.sqrt(p * (1 - p) / n)


@pytest.mark.parametrize("dist", ["uniform", "gaussian"])
def test_zero_posture_noise_resets_to_the_home_keyframe(dist):
    x = posture_offsets("walker2d", 0.0, dist, 5, seed=1)
    np.testing.assert_array_equal(x, 0.0)


def test_each_episode_draws_a_fresh_initial_posture():
    x = posture_offsets("ant", 0.1, "uniform", 20, seed=3)
    assert len({tuple(r) for r in x}) == 20


# ---- action noise ------------------------------------------------------------------------

def applied_noise(env, steps, action_fn, resets_ok=True):
    """Runs `steps` steps (resetting after episode ends) and returns, per step, the step index
    within its episode and physics.data.ctrl minus the policy's action."""
    n = env.action_spec().shape[0]
    rng = np.random.default_rng(0)
    ts = env.reset()
    t_in_episode, noise = [], []
    t = 0
    for _ in range(steps):
        if ts.last():
            assert resets_ok
            ts, t = env.reset(), 0
        a = action_fn(rng, n)
        ts = env.step(a)
        noise.append(env.physics.data.ctrl.copy() - a)
        t_in_episode.append(t)
        t += 1
    return np.array(t_in_episode), np.array(noise)


def small_actions(rng, n):
    return rng.uniform(-0.05, 0.05, n)


@pytest.mark.parametrize("sigma", [0.01, 0.1, 0.3])
def test_fixed_action_noise_has_std_sigma_fresh_every_step_and_joint(sigma):
    env = T.load("halfcheetah", reward="rl", seed=5, init_noise=0.1, action_noise=sigma)
    _, e = applied_noise(env, 600, small_actions)
    n = e.size
    assert abs(e.mean()) < 5 * sigma / np.sqrt(n)
    # (at 0.3 the [-1, 1] clip cuts 0.1 % of the draws: negligible at this tolerance)
    assert e.std() == pytest.approx(sigma, rel=5 * np.sqrt(0.5 / n) + 0.005)
    lag1 = np.corrcoef(e[:-1].ravel(), e[1:].ravel())[0, 1]
    assert abs(lag1) < 5 / np.sqrt(n)
    across = np.corrcoef(e.T)[np.triu_indices(e.shape[1], 1)]
    assert np.abs(across).max() < 5 / np.sqrt(len(e))


def test_fixed_action_noise_applies_on_episodes_that_end_early():
    env = T.load("hopper", reward="ea", seed=5, init_noise=0.1, action_noise=0.05)
    t, e = applied_noise(env, 1000, small_actions)
    assert (t == 0).sum() > 3  # several episodes
    assert e.std() == pytest.approx(0.05, rel=0.1)


def test_zero_action_noise_gives_ctrl_equal_to_the_clipped_action():
    env = T.load("ant", reward="rl", seed=5, init_noise=0.1, action_noise=0.0)
    rng = np.random.default_rng(1)
    env.reset()
    for _ in range(100):
        a = rng.uniform(-2.0, 2.0, 8)
        ts = env.step(a)
        np.testing.assert_array_equal(env.physics.data.ctrl, np.clip(a, -1.0, 1.0))
        if ts.last():
            env.reset()


def binned_sigma(t, e, edges):
    """Robust per-bin std (median |noise| / 0.6745): unaffected by the [-1, 1] clip."""
    centres, sig = [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (t >= lo) & (t < hi)
        centres.append(t[sel].mean())
        sig.append(np.median(np.abs(e[sel])) * MAD_TO_STD)
    return np.array(centres), np.array(sig)


@pytest.mark.parametrize("action_max", [0.36, 0.55])
def test_inc_episode_noise_rises_linearly_from_0_01_to_action_max_at_step_1000(action_max):
    # HalfCheetah under R-RL never ends early, so every episode covers steps 0..999
    env = T.load("halfcheetah", reward="rl", seed=9, init_noise=0.1, action_noise=0.01,
                 schedule="inc_episode", action_max=action_max)
    t, e = applied_noise(env, 3000, lambda rng, n: np.zeros(n), resets_ok=True)
    assert t.max() == 999 and (t == 0).sum() == 3
    expected = 0.01 + (action_max - 0.01) * t / 1000.0
    # standardised by the promised sigma(t), the noise has unit std in every part of the episode
    _, z_sig = binned_sigma(t, e / expected[:, None], np.arange(0, 1001, 100))
    np.testing.assert_allclose(z_sig, 1.0, rtol=0.1)
    # and a straight line fitted to the measured sigma has the promised slope
    centres, sig = binned_sigma(t, e, np.arange(0, 1001, 100))
    slope, _ = np.polyfit(centres[1:], sig[1:], 1)
    assert slope * 1000 == pytest.approx(action_max - 0.01, rel=0.08)
    # the very start is at 0.01, far below action_max
    first = np.median(np.abs(e[t < 20])) * MAD_TO_STD
    assert first == pytest.approx(0.01 + (action_max - 0.01) * 0.01, rel=0.3)


@pytest.mark.parametrize("progress", [0.0, 0.01, 0.3, 1.0])
def test_inc_generation_noise_follows_task_progress(progress):
    env = T.load("halfcheetah", reward="rl", seed=10, init_noise=0.1, action_noise=0.01,
                 schedule="inc_generation", action_max=0.55)
    env.task.progress = progress
    t, e = applied_noise(env, 400, lambda rng, n: np.zeros(n))
    expected = max(0.01, 0.55 * progress)
    first, second = (np.median(np.abs(e[t < 200])) * MAD_TO_STD,
                     np.median(np.abs(e[t >= 200])) * MAD_TO_STD)
    assert first == pytest.approx(expected, rel=0.15)   # constant within the episode
    assert second == pytest.approx(expected, rel=0.15)


def test_inc_generation_noise_changes_when_progress_is_raised_between_episodes():
    env = T.load("hopper", reward="rl", seed=10, init_noise=0.1, action_noise=0.01,
                 schedule="inc_generation", action_max=0.55)
    levels = []
    for progress in (0.2, 0.8):
        env.task.progress = progress
        _, e = applied_noise(env, 300, lambda rng, n: np.zeros(n))
        levels.append(np.median(np.abs(e)) * MAD_TO_STD)
    np.testing.assert_allclose(levels, [0.11, 0.44], rtol=0.15)


def test_reward_costs_use_the_noisy_unclipped_action():
    # R-RL stall = -0.1 * mean(a^2): with a = 3 (clipped to 1 in the motors) it must be ~ -0.9
    env = T.load("halfcheetah", reward="rl", seed=1, init_noise=0.0, action_noise=0.01)
    env.reset()
    env.step(np.full(6, 3.0))
    np.testing.assert_array_equal(env.physics.data.ctrl, 1.0)
    assert env.task.reward_terms["stall"] == pytest.approx(-0.1 * 9.0, rel=0.02)
    # the noise itself is in the cost: at a = 0, stall = -0.1 * mean(noise^2) != 0
    env = T.load("halfcheetah", reward="rl", seed=1, init_noise=0.0, action_noise=0.3)
    env.reset()
    env.step(np.zeros(6))
    e = env.physics.data.ctrl.copy()  # unclipped at this size
    assert np.abs(e).max() < 1.0
    assert env.task.reward_terms["stall"] == pytest.approx(-0.1 * np.mean(e ** 2), rel=1e-9)


# ---- the noise value object ---------------------------------------------------------------------

def test_the_noise_value_object_is_validated_when_made_naming_the_key_of_the_way_it_was_given():
    import dataclasses
    from mjvar.variations import OPTIONAL_KEYS, NoiseConfig
    n = NoiseConfig(init=0.03, init_dist="gaussian", action=0.01, schedule="inc_episode", action_max=0.55)
    with pytest.raises(dataclasses.FrozenInstanceError):
        n.action = 0.3
    assert NoiseConfig.from_dict(n.to_dict()) == n and set(n.to_dict()) == {f.name for f in dataclasses.fields(n)
                                                                             if f.name not in OPTIONAL_KEYS}
    # the body variations' and iv_target's keys are written where they are not at their defaults
    m = dataclasses.replace(n, mass=0.2, body_scope="global")
    assert NoiseConfig.from_dict(m.to_dict()) == m and set(m.to_dict()) - set(n.to_dict()) == {"mass", "body_scope"}
    with pytest.raises(ValueError, match=r"noise block with \['evil'\]; allowed keys: init, init_dist"):
        NoiseConfig.from_dict({**n.to_dict(), "evil": 1})
    with pytest.raises(ValueError, match=r"noise.action=-1 is not allowed"):
        NoiseConfig(action=-1)
    # the keywords of load() and the Gymnasium environments: their own names in the errors
    assert NoiseConfig.from_keywords(init_noise=0.03, init_dist="gaussian", action_noise=0.01,
                                     schedule="inc_episode", action_max=0.55) == n
    assert NoiseConfig.from_keywords() == NoiseConfig()
    with pytest.raises(ValueError, match=r"^action_noise=-1 is not allowed"):
        NoiseConfig.from_keywords(action_noise=-1)
    with pytest.raises(ValueError, match=r"^schedule='inc_generation' needs action_max"):
        NoiseConfig.from_keywords(schedule="inc_generation")
    with pytest.raises(TypeError, match="unknown noise keyword 'action'"):
        NoiseConfig.from_keywords(action=0.1)
    assert n.with_keywords(init_noise=0.0) == dataclasses.replace(n, init=0.0)
    with pytest.raises(ValueError, match=r"^init_noise=nan"):
        n.with_keywords(init_noise=float("nan"))


def test_load_takes_the_noise_object_or_its_keywords_and_both_give_the_same_episodes():
    from mjvar.variations import NoiseConfig
    noise = NoiseConfig(init=0.05, init_dist="gaussian", action=0.2)
    a = T.load("hopper", noise=noise, seed=4)
    b = T.load("hopper", init_noise=0.05, init_dist="gaussian", action_noise=0.2, seed=4)
    assert a.task.noise == b.task.noise == noise
    for env in (a, b):
        env.reset()
    for _ in range(5):
        x, y = a.step(np.full(3, 0.1)), b.step(np.full(3, 0.1))
        np.testing.assert_array_equal(x.observation["observations"], y.observation["observations"])
    with pytest.raises(TypeError, match="given together"):
        T.load("hopper", noise=noise, action_noise=0.1)
    with pytest.raises(TypeError, match="must be a NoiseConfig"):
        T.load("hopper", noise={"action": 0.1})
