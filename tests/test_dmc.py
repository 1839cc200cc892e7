"""dm_control suite tasks (`task=dmc:<domain>-<task>`, mjvar.tasks.dmc) and the generic
evaluation path (mjvar.evaluation.generic): the suite's task under mjvar's episode seeds,
posture and action noise; the generic path on a kernel robot gives the kernel's returns,
lengths and observations bit for bit; bad input refused in one line."""
import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import mjvar.tasks as T
from mjvar.evaluation.evaluator import PopulationEvaluator
from mjvar.evaluation.generic import GenericEvaluator
from mjvar.evaluation.parallel import LocalBackend
from mjvar.policy import MLPPolicy, Normalizer
from mjvar.tasks import dmc, registry
from mjvar.variations import NoiseConfig, draw_episode_noise, init_noise

REPO = pathlib.Path(__file__).resolve().parents[1]


def test_the_suite_task_list_read_from_its_source_is_the_suites():
    from dm_control import suite
    assert dmc.suite_tasks() == suite.ALL_TASKS
    assert "dmc:walker-walk" in dmc.names() and "dmc:cheetah-run" in dmc.names()


def _population(spec, n=4, hidden=8, seed=0, scale=1.0):
    policy = MLPPolicy(spec.obs_size, spec.act_size, hidden)
    rng = np.random.default_rng(seed)
    params = np.stack([policy.init_params(rng) for _ in range(n)]) * scale
    norm = Normalizer(spec.obs_size)
    norm.update(rng.standard_normal((50, spec.obs_size)))
    return policy, params, norm


@pytest.mark.parametrize("robot,noise", [("hopper", NoiseConfig(init=0.1, action=0.05)),
                                         ("walker2d", NoiseConfig(init=0.1, action=0.01, friction=0.2)),
                                         ("ant", NoiseConfig(init=0.1, action=0.01, mass=0.2, length=0.1))],
                         ids=["hopper", "walker2d-friction", "ant-mass-length"])
def test_the_generic_path_on_a_kernel_robot_is_the_kernel_bit_for_bit(robot, noise):
    spec = T.get_spec(robot)
    policy, params, norm = _population(spec, scale=2.0)
    seeds = np.array([[11, 12], [13, -1], [15, 16], [17, 18]])   # -1: no episode
    mask = np.array([True, False, True, True])
    kernel = PopulationEvaluator(spec, "ea", noise, policy, workers=2).evaluate(params, norm, seeds, progress=0.3,
                                                                                 record_obs=mask)
    results = [GenericEvaluator(spec, "ea", noise, policy, workers=w).evaluate(params, norm, seeds, progress=0.3,
                                                                               record_obs=mask) for w in (1, 2)]
    for generic in results:   # whatever the threads
        assert generic.returns.tobytes() == kernel.returns.tobytes()
        assert np.array_equal(generic.lengths, kernel.lengths) and np.array_equal(generic.diverged, kernel.diverged)
        assert generic.observations.tobytes() == kernel.observations.tobytes()
    assert kernel.lengths[1, 1] == 0 and kernel.steps > 8 * 5


def test_the_backend_evaluates_a_suite_task_through_the_generic_path():
    backend = LocalBackend("dmc:cartpole-balance", "ea", NoiseConfig(init=0.05, action=0.05), 4, workers=2)
    assert isinstance(backend.evaluator, GenericEvaluator)
    assert isinstance(LocalBackend("hopper", "ea", NoiseConfig(), 4).evaluator, PopulationEvaluator)
    assert isinstance(LocalBackend("hopper", "ea", NoiseConfig(), 4, generic=True).evaluator, GenericEvaluator)
    policy = backend.policy
    params = np.stack([policy.init_params(np.random.default_rng(i)) for i in range(2)])
    a = backend.evaluate(params, Normalizer(policy.obs_size), np.array([[3], [4]]), record_obs=True)
    b = backend.evaluate(params, Normalizer(policy.obs_size), np.array([[3], [4]]), record_obs=True)
    assert a.returns.tobytes() == b.returns.tobytes() and a.observations.shape == (2000, policy.obs_size)
    assert np.all(a.lengths == 1000) and np.all(a.returns > 0)


def _episode(env, seed, steps=50, action=None):
    env.task.next_episode_seed = seed
    ts = env.reset()
    qpos0 = env.physics.data.qpos.copy()
    rewards, ctrls = [], []
    for _ in range(steps):
        ts = env.step(np.zeros(env.task.spec.act_size) if action is None else action)
        rewards.append(ts.reward)
        ctrls.append(env.physics.data.ctrl.copy())
    return qpos0, np.array(rewards), np.array(ctrls), ts.observation["observations"]


def test_a_suite_episode_is_its_episode_seeds_and_the_noise_is_mjvars():
    quiet = T.load("dmc:walker-walk")
    noisy = T.load("dmc:walker-walk", init_noise=0.1, action_noise=0.05)
    spec = quiet.task.spec
    assert (spec.obs_size, spec.act_size) == (24, 6) and registry.get("dmc:walker-walk") == spec
    q0, r0, c0, o0 = _episode(quiet, 7)
    q1, r1, c1, o1 = _episode(T.load("dmc:walker-walk"), 7)
    assert q0.tobytes() == q1.tobytes() and r0.tobytes() == r1.tobytes() and o0.shape == (24,)
    assert _episode(quiet, 8)[0].tobytes() != q0.tobytes()   # the suite's own random start: from the seed
    qn, _, cn, _ = _episode(noisy, 7)
    draws = draw_episode_noise([7], spec.act_size, "uniform")
    joints = dmc.actuated_joints(noisy.physics.model.ptr)
    expected = q0.copy()
    expected[joints] += init_noise(NoiseConfig(init=0.1), draws.init_unit[0][:len(joints)])
    assert np.array_equal(qn, expected)                                       # posture noise on the actuated joints
    assert np.array_equal(cn[0], np.clip(0.05 * draws.action_unit[0, 0], -1, 1))   # action noise on the action
    assert not np.array_equal(cn[1], cn[0])


@pytest.mark.parametrize("kind", ["friction", "mass", "strength", "length"])
def test_body_variations_vary_a_suite_model_and_leave_it_nominal_after(kind):
    """The body kinds on a suite task's own model, as on the kernel robots' (mjvar.tasks.bodies):
    an episode's model is its seed's; an episode without them has the nominal model back."""
    from mjvar.tasks import bodies
    env = T.load("dmc:walker-walk", **{kind: 0.3})
    model = env.physics.model.ptr
    nominal = {f: getattr(model, f).copy() for f in bodies.FIELDS}
    varied = []
    for seed in (5, 5, 6):
        env.task.next_episode_seed = seed
        env.reset()
        varied.append({f: getattr(model, f).copy() for f in bodies.KIND_FIELDS[kind]})
    field = {"friction": "geom_friction", "mass": "body_mass", "strength": "actuator_gear", "length": "body_pos"}[kind]
    assert np.array_equal(varied[0][field], varied[1][field]) and not np.array_equal(varied[0][field], varied[2][field])
    assert not np.array_equal(varied[0][field], nominal[field])
    env.task.noise = NoiseConfig()
    _episode(env, 7, steps=1)
    assert all(np.array_equal(getattr(model, f), nominal[f]) for f in bodies.FIELDS)


@pytest.mark.parametrize("call,fragment", [
    (lambda: T.load("dmc:walker-fly"), "task='dmc:walker-fly' is not a dm_control suite task; allowed: "
                                       "dmc:walker-stand, dmc:walker-walk, dmc:walker-run"),
    (lambda: T.load("dmc:wlker-walk"), "allowed: dmc:<domain>-<task> with a domain of acrobot,"),
    (lambda: T.load("dmc:walker-walk", reward="rl"), "has the dm_control suite's own reward: allowed reward=ea"),
    (lambda: T.load("dmc:walker-walk", reward_alive=0.5), "has the dm_control suite's own reward"),
])
def test_bad_input_on_a_suite_task_is_one_line(call, fragment):
    with pytest.raises(ValueError) as e:
        call()
    assert fragment in str(e.value) and "\n" not in str(e.value), str(e.value)


def _cli(args, cwd, timeout=400):
    env = {**os.environ, "PYTHONPATH": str(REPO), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    return subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)


def _one_line(res):
    return [x for x in res.stderr.splitlines() if "GLFW" not in x and "warnings.warn" not in x]


def test_the_command_line_refuses_a_bad_suite_task_before_hydra_starts(tmp_path):
    for args, fragment in [(["task=dmc:walker-fly"], "not a dm_control suite task"),
                           (["task=dmc:walker-walk", "reward.alive=0.5"], "the dm_control suite's own reward"),
                           (["task=dmc:walker-walk", "reward=rl"], "the dm_control suite's own reward")]:
        res = _cli(["-m", "mjvar.train", *args, f"hydra.run.dir={tmp_path}/run"], tmp_path)
        err = _one_line(res)
        assert res.returncode == 2 and len(err) == 1 and fragment in err[0], res.stderr
        assert not (tmp_path / "run").exists()


def test_a_suite_task_trains_with_iv_and_scans_from_the_command_line(tmp_path):
    run = tmp_path / "run"
    res = _cli(["-m", "mjvar.train", "task=dmc:cartpole-balance", "es.pop_size=4", "task.hidden=4",
                "es.max_steps=4000", "noise.init=0.05", "parallel.workers=2", f"hydra.run.dir={run}"], tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    rows = [json.loads(x) for x in (run / "progress.jsonl").read_text().splitlines()]
    assert rows and all(np.isfinite(r["iv"]) for r in rows) and (run / "tb").is_dir()
    assert json.loads((run / "run.json").read_text())["task"]["name"] == "dmc:cartpole-balance"
    res = _cli(["-m", "mjvar.ivscan", f"run={run}", "grid=[0,0.1]", "repeats=1", "pop_size=4"], tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]


def test_the_bench_reports_the_generic_path_against_the_kernel_on_the_same_calls():
    from mjvar.apps import bench
    spec = T.get_spec("hopper")
    policy, params, norm = _population(spec, n=6)
    noise = NoiseConfig(init=0.1, action=0.01)
    calls = [(params, np.arange(6)[:, None])]
    kernel = PopulationEvaluator(spec, "ea", noise, policy, workers=2)
    out = bench._generic_rates(spec, "ea", noise, policy, norm, calls, 2, kernel)
    assert set(out) == {"generic_steps_per_s", "generic_kernel_steps_per_s", "generic_to_kernel",
                        "generic_scaling_2_workers"}
    assert 0 < out["generic_to_kernel"] < 1   # Python per step costs more than the kernel's C
    assert out["generic_to_kernel"] == out["generic_steps_per_s"] / out["generic_kernel_steps_per_s"]
