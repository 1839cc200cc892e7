"""Parallel execution: worker counts, the Ray backend, Hydra launchers, the benchmark CLI.

Promise: an evaluation's result depends only on parameters, normaliser and episode
seeds, never on how many threads, processes or machines computed it.
"""
import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from mjvar.config import paper_task
from mjvar.apps.bench import KEYS, _population
from mjvar.evaluation.parallel import LocalBackend
from mjvar.variations import NoiseConfig

REPO = pathlib.Path(__file__).resolve().parents[1]
NOISE = NoiseConfig(init=0.1, action=0.05)


def _setup(task="hopper"):
    spec, policy, params, norm = _population(task, 0)
    norm.update(np.random.default_rng(0).normal(size=(200, spec.obs_size)))
    seeds = np.repeat(np.random.default_rng(1).integers(0, 2**31 - 1, size=(len(params) // 2, 2)), 2, axis=0)
    return spec, params, norm, seeds


def _same(a, b):
    np.testing.assert_array_equal(a.returns, b.returns)
    np.testing.assert_array_equal(a.lengths, b.lengths)
    np.testing.assert_array_equal(a.diverged, b.diverged)


@pytest.mark.parametrize("task", ["hopper", "ant"])
def test_local_backend_results_do_not_depend_on_the_worker_count(task):
    spec, params, norm, seeds = _setup(task)
    one = LocalBackend(task, "rl", NOISE, paper_task(task).hidden, workers=1).evaluate(params, norm, seeds)
    two = LocalBackend(task, "rl", NOISE, paper_task(task).hidden, workers=2).evaluate(params, norm, seeds)
    _same(one, two)


def _train_rows(tmp_path, name, *overrides):
    from hydra import compose, initialize_config_dir
    from mjvar.config import from_hydra
    from mjvar.apps.train import train
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        cfg = from_hydra(compose("config", overrides=[
            "es.pop_size=6", "task.hidden=8", "es.max_steps=100000", "log.console=false", *overrides]))
    out = train(cfg, tmp_path / name, stop_after=3)
    rows = [json.loads(l) for l in (tmp_path / name / "progress.jsonl").read_text().splitlines()]
    for r in rows:
        r.pop("wall_s"), r.pop("steps_per_s")
    return out, rows


def test_training_is_identical_with_one_or_two_workers(tmp_path):
    a, rows_a = _train_rows(tmp_path, "w1", "parallel.workers=1")
    b, rows_b = _train_rows(tmp_path, "w2", "parallel.workers=2")
    np.testing.assert_array_equal(a["center"], b["center"])
    assert rows_a == rows_b


@pytest.fixture(scope="module")
def ray_local():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def test_ray_backend_gives_the_local_backends_results(ray_local):
    from mjvar.evaluation.parallel import RayBackend
    spec, params, norm, seeds = _setup("hopper")
    local = LocalBackend("hopper", "ea", NOISE, paper_task("hopper").hidden, workers=2).evaluate(params, norm, seeds, record_obs=False)
    backend = RayBackend("hopper", "ea", NOISE, paper_task("hopper").hidden, actors=2)
    try:
        remote = backend.evaluate(params, norm, seeds)
        _same(local, remote)
        one = backend.evaluate(params[:1], norm, seeds[:1, :1], record_obs=True)
        ref = LocalBackend("hopper", "ea", NOISE, paper_task("hopper").hidden).evaluate(params[:1], norm, seeds[:1, :1], record_obs=True)
        np.testing.assert_array_equal(one.observations, ref.observations)
    finally:
        backend.close()


def test_a_lost_ray_actor_is_replaced_and_its_chunk_rerun_with_the_same_results(ray_local):
    from mjvar.evaluation.parallel import RayBackend
    spec, params, norm, seeds = _setup("hopper")
    local = LocalBackend("hopper", "ea", NOISE, paper_task("hopper").hidden, workers=2).evaluate(params, norm, seeds)
    backend = RayBackend("hopper", "ea", NOISE, paper_task("hopper").hidden, actors=2)
    try:
        ray_local.kill(backend.actors[1])          # a node dies between generations
        _same(local, backend.evaluate(params, norm, seeds))
        assert backend.lost_actors == 1
        _same(local, backend.evaluate(params, norm, seeds))   # and the replacement stays
        assert backend.lost_actors == 1
    finally:
        backend.close()


def test_ray_gives_up_with_a_clear_error_after_a_few_lost_actors(ray_local):
    from mjvar.evaluation.parallel import RayBackend
    spec, params, norm, seeds = _setup("hopper")
    backend = RayBackend("hopper", "ea", NOISE, paper_task("hopper").hidden, actors=1)
    make = backend._new_actor

    def doomed():                                   # every replacement dies at once too
        actor = make()
        ray_local.kill(actor)
        return actor
    backend._new_actor = doomed
    try:
        ray_local.kill(backend.actors[0])
        with pytest.raises(RuntimeError, match=r"Ray lost 4 evaluation actors .* resume the run"):
            backend.evaluate(params, norm, seeds)
    finally:
        backend.close()


def _cpus_free(ray, n, timeout=60):
    import time
    deadline = time.monotonic() + timeout
    while ray.available_resources().get("CPU", 0) != n:
        assert time.monotonic() < deadline, ray.available_resources()
        time.sleep(0.1)


def test_ray_with_every_actor_lost_and_no_cpu_for_a_replacement_stops_after_its_timeout(ray_local):
    """No stall: the run waits REPLACE_TIMEOUT_S for a replacement, then a one-line error.
    Every wait it asks Ray for is finite and ends by the deadline (each recorded with the
    moment it was asked, against REPLACE_TIMEOUT_S after the call began, give or take 1 s:
    the call's start to its deadline took 0.03-0.08 s in 3 runs here); the wall clock is held
    to the deadline from below and, from above, to 120 s, far beyond what Ray adds to its own
    timeouts (3.03-3.09 s in all in those runs) and far below the hogs' 600 s: a run waiting
    for a free CPU would get one only when a hog ends, and would evaluate instead of raising."""
    import time
    from mjvar.evaluation.parallel import BackendLost, RayBackend
    spec, params, norm, seeds = _setup("hopper")
    backend = RayBackend("hopper", "ea", NOISE, paper_task("hopper").hidden, actors=1)
    backend.REPLACE_TIMEOUT_S = 3.0
    waits, promote = [], backend._promote

    def counted(timeout=0.0, every=False):
        waits.append((time.monotonic(), timeout))
        return promote(timeout=timeout, every=every)
    backend._promote = counted
    hog = ray_local.remote(num_cpus=1)(lambda s: time.sleep(s))     # a task holding a CPU while it sleeps
    hogs = [hog.remote(600)]
    try:
        ray_local.get(backend.actors[0].ready.remote())
        _cpus_free(ray_local, 0)
        ray_local.kill(backend.actors[0])              # its node is lost ...
        _cpus_free(ray_local, 1)
        hogs.append(hog.remote(600))
        _cpus_free(ray_local, 0)                       # ... and its CPU taken: none is free
        t0 = time.monotonic()
        waits.clear()
        with pytest.raises(BackendLost, match=r"Ray lost every evaluation actor and no replacement started "
                                              r"within 3 s \(the cluster has no free CPU for one\)"):
            backend.evaluate(params, norm, seeds)
        raised = time.monotonic()
        deadline = t0 + backend.REPLACE_TIMEOUT_S
        assert waits and all(w is not None and 0 <= w and t + w <= deadline + 1.0 for t, w in waits), (t0, waits)
        assert 3.0 <= raised - t0 < 120, raised - t0
    finally:
        backend.close()
        for h in hogs:
            ray_local.cancel(h, force=True)
        _cpus_free(ray_local, 2)


def test_training_on_ray_matches_local_training(tmp_path, ray_local):
    a, rows_a = _train_rows(tmp_path, "local")
    b, rows_b = _train_rows(tmp_path, "ray", "parallel.backend=ray", "parallel.ray_tasks=2")
    np.testing.assert_array_equal(a["center"], b["center"])
    assert rows_a == rows_b


def _cli(*args, timeout=300):
    env = dict(os.environ, MUJOCO_GL="egl")
    return subprocess.run([sys.executable, "-m", *args], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=timeout)


@pytest.mark.parametrize("launcher", ["submitit_local", "joblib"])
def test_hydra_launcher_runs_a_two_job_sweep(tmp_path, launcher):
    pytest.importorskip({"submitit_local": "hydra_plugins.hydra_submitit_launcher",
                         "joblib": "hydra_plugins.hydra_joblib_launcher"}[launcher])
    sweep = tmp_path / "sweep"
    out = _cli("mjvar.train", "-m", f"hydra/launcher={launcher}", "es.seed=0,1", "es.max_steps=1500",
               "es.pop_size=4", "task.hidden=4", "log.console=false", f"hydra.sweep.dir={sweep}")
    assert out.returncode == 0, out.stderr[-2000:]
    runs = sorted(p.parent for p in sweep.glob("*/run.json"))
    assert len(runs) == 2
    seeds = sorted(json.loads((r / "run.json").read_text())["es"]["seed"] for r in runs)
    assert seeds == [0, 1]
    for r in runs:
        assert (r / "best.npz").is_file() and (r / "progress.jsonl").read_text().strip()


def test_bench_cli_writes_every_documented_key(tmp_path):
    out_file = tmp_path / "bench.json"
    out = _cli("mjvar.bench", "task=hopper", "min_steps=2000", "dm_steps=200", f"out={out_file}")
    assert out.returncode == 0, out.stderr[-2000:]
    data = json.loads(out_file.read_text())
    assert set(data) == {"hopper"}
    row = data["hopper"]
    for key in KEYS:
        assert np.isfinite(row[key]) and row[key] > 0, key
    assert row["pop_size"] == 40
    assert abs(row["ratio_to_ceiling"] - row["steps_per_s"] / row["ceiling_steps_per_s"]) < 1e-9
    assert "a/b ceiling" in out.stdout


def test_bench_rejects_an_unknown_key_or_robot():
    out = _cli("mjvar.bench", "robot=hopper")
    assert out.returncode == 2 and "unknown key 'robot'" in out.stderr
    out = _cli("mjvar.bench", "task=snake")
    assert out.returncode == 2 and "snake" in out.stderr
