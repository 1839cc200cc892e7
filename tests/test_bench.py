"""mjvar.bench's instruments, as the evaluator's recorder hook: what they record is the
episode the evaluator ran (checked against the dm_control environment step by step), and
recording changes nothing about the episode."""
import mujoco
import numpy as np

from mjvar.apps.bench import StepRecorder
from mjvar.evaluation.evaluator import PopulationEvaluator
from test_evaluator import NOISE, controllers, load_env


def test_the_recorder_sees_the_episodes_reset_state_and_applied_controls_and_changes_nothing():
    spec, policy, params, norm = controllers("hopper", 2, seed=4)
    ev = PopulationEvaluator(spec, "ea", NOISE, policy, workers=1, max_steps=120)
    seeds = np.array([[11, 12], [13, 14]])                   # [P, k]: simulation e*P + i
    plain = ev.evaluate(params, norm, seeds)
    rec = StepRecorder(ev, seeds.size, controls=True, timing=True)
    res = ev.evaluate(params, norm, seeds, recorder=rec)
    assert np.array_equal(res.returns, plain.returns) and np.array_equal(res.lengths, plain.lengths)
    assert rec.physics_seconds > 0.0
    env = load_env("hopper", "ea", NOISE)
    kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    weights = policy.unflatten(params)
    for (i, e), seed in np.ndenumerate(seeds):
        sim, n = e * len(params) + i, res.lengths[i, e]
        env.task.next_episode_seed = int(seed)
        ts = env.reset()
        state = np.empty(mujoco.mj_stateSize(env.physics.model.ptr, kind))
        mujoco.mj_getState(env.physics.model.ptr, env.physics.data.ptr, state, kind)
        np.testing.assert_array_equal(rec.initial_state[sim], state)
        for t in range(n):
            action = policy.act(weights, norm(ts.observation["observations"][None]), rows=np.array([i]))[0]
            ts = env.step(action)
            np.testing.assert_array_equal(rec.controls[sim, t], env.physics.data.ctrl)
        assert not rec.controls[sim, n:].any()              # nothing after the episode ended


def test_without_timing_the_recorder_measures_no_time():
    spec, policy, params, norm = controllers("hopper", 2, seed=5)
    ev = PopulationEvaluator(spec, "ea", NOISE, policy, workers=1, max_steps=50)
    rec = StepRecorder(ev, 2, controls=True)
    ev.evaluate(params, norm, np.array([[1], [2]]), recorder=rec)
    assert rec.physics_seconds == 0.0 and rec.controls.any()
