"""Experiment sweeps: the presets' scale option and a sweep that survives a cut.

A sweep re-run with the same command and `hydra.sweep.dir` skips its finished runs (their
files untouched) and resumes its unfinished ones from their checkpoints, ending exactly
where the uninterrupted sweep ends.
"""
import json
import os
import pathlib
import re
import shlex
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

import mjvar.config  # noqa: F401  (registers the schema conf/config.yaml names in Hydra's ConfigStore)
from mjvar.store.checkpoint import load_checkpoint, load_controller

REPO = pathlib.Path(__file__).resolve().parents[1]
CONF = REPO / "conf"
TINY = ["es.pop_size=4", "task.hidden=4", "es.max_steps=30000", "log.checkpoint_every=1",
        "log.console=true", "parallel.workers=1", "task=hopper", "es.seed=0,1"]


def _compose(*overrides):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose("config", overrides=list(overrides), return_hydra_config=True)


@pytest.mark.parametrize("experiment,conditions", [
    ("posture", {"task": "hopper,walker2d,halfcheetah,ant,humanoid", "reward": "ea,rl", "noise.init": "0.1,0.03"}),
    ("episodes", {"task": "hopper,walker2d,halfcheetah,ant,humanoid", "reward": "ea", "es.episodes": "1,2,3,5,10"}),
    ("action_noise", {"task": "hopper,halfcheetah,ant", "reward": "ea,rl",
                      "noise": "a001,a03,a06,inc_ep036,inc_ep055,inc_gen055"}),
    ("iv_order", {"task": "hopper,walker2d,halfcheetah,ant,humanoid", "reward": "ea", "noise.init": "0.1"}),
])
@pytest.mark.parametrize("scale,seeds", [("full", "range(10)"), ("small", "range(5)")])
def test_a_preset_keeps_the_papers_conditions_and_its_scale_sets_seeds_and_budget(experiment, conditions,
                                                                                  scale, seeds):
    overrides = [f"+experiment={experiment}"] + ([f"scale={scale}"] if scale != "full" else [])
    for task in ("hopper", "humanoid"):
        cfg = _compose(*overrides, f"task={task}")
        params = dict(cfg.hydra.sweeper.params)
        assert params == {"es.seed": seeds, **conditions}
        assert list(params)[0] == "es.seed"    # seeds outermost: a cut sweep has every condition
        full = {"hopper": 50_000_000, "humanoid": 100_000_000}[task]
        assert cfg.es.max_steps == (full if scale == "full" else full // 10)
        assert cfg.hydra.sweep.dir == f"outputs/experiments/{experiment}_{scale}"


def test_scale_without_an_experiment_preset_is_a_one_line_error(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "mjvar.train", "scale=small"], cwd=tmp_path,
                          capture_output=True, text=True, env=dict(os.environ, MUJOCO_GL="disable"))
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "mjvar.train: configuration error: scale= sets the seeds and budget of an experiment preset; "
        "add one: +experiment=posture | episodes | action_noise"]
    assert not (tmp_path / "outputs").exists()


def test_an_unknown_scale_names_the_choices(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "mjvar.train", "-m", "+experiment=posture", "scale=huge"],
                          cwd=tmp_path, capture_output=True, text=True, env=dict(os.environ, MUJOCO_GL="disable"))
    assert proc.returncode == 2
    assert "scale='huge': there is no scale/huge.yaml; allowed: full, small" in proc.stderr


def _sweep(sweep_dir, *extra):
    env = dict(os.environ, MUJOCO_GL="disable")
    return subprocess.Popen([sys.executable, "-m", "mjvar.train", "-m", *TINY, *extra,
                             f"hydra.sweep.dir={sweep_dir}"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def _result(run):
    rows = [json.loads(x) for x in (run / "progress.jsonl").read_text().splitlines()]
    for r in rows:
        r.pop("wall_s"), r.pop("steps_per_s")
    state = load_checkpoint(run / "checkpoint.pt")
    return rows, load_controller(run / "best.npz").params, state["es"]["center"].numpy()


def _ours(run):
    """mjvar's files of a run and their modification times (Hydra rewrites its own .hydra/
    and appends to its job log at every launch; the lock file is opened by every writer)."""
    return {f: f.stat().st_mtime_ns for f in run.rglob("*")
            if f.is_file() and ".hydra" not in f.parts and f.suffix != ".log" and f.name != ".mjvar.lock"}


def test_a_sweep_killed_mid_way_and_re_run_skips_finished_runs_and_ends_as_the_uninterrupted_one(tmp_path):
    ref = tmp_path / "ref"
    p = _sweep(ref)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err[-2000:]
    runs = ["0_hopper_ea", "1_hopper_ea"]
    assert sorted(d.name for d in ref.iterdir() if d.is_dir()) == runs

    cut = tmp_path / "cut"
    p = _sweep(cut)
    second = cut / runs[1] / "checkpoint.pt"
    deadline = time.time() + 300
    while not second.exists() and time.time() < deadline and p.poll() is None:
        time.sleep(0.02)
    os.killpg(p.pid, signal.SIGKILL)            # the whole sweep, mid-way through its second run
    p.wait()
    state = load_checkpoint(second)
    assert 0 < state["steps"] < 30000            # the cut left the second run unfinished
    first_files = _ours(cut / runs[0])

    p = _sweep(cut)                               # the same command again
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err[-2000:]
    assert f"{cut / runs[0]}: already finished" in out
    assert f"resuming {cut / runs[1]} at generation {state['generation']}" in out
    # the finished run was left as it was: no file of ours written, none added
    assert _ours(cut / runs[0]) == first_files
    for run in runs:
        a, b = _result(ref / run), _result(cut / run)
        assert a[0] == b[0]                              # every generation's row
        np.testing.assert_array_equal(a[1], b[1])        # the best controller
        np.testing.assert_array_equal(a[2], b[2])        # the ES centre


def test_a_re_run_may_change_cores_and_logging_but_not_what_decides_the_results(tmp_path):
    sweep = tmp_path / "s"
    p = _sweep(sweep, "es.max_steps=2000")
    assert p.wait(timeout=300) == 0
    p = _sweep(sweep, "es.max_steps=2000", "parallel.workers=2", "log.console=false", "log.checkpoint_every=5")
    assert p.wait(timeout=300) == 0
    p = _sweep(sweep, "es.max_steps=3000")
    _, err = p.communicate(timeout=300)
    assert p.returncode == 2
    assert "written with another configuration (es.max_steps differ)" in err


def test_a_plain_sweep_names_its_folder_and_the_command_that_resumes_it(tmp_path):
    """Without a fixed hydra.sweep.dir a sweep lands in a new timestamped folder: the driver's
    first line names it and the command to resume it, and that command skips the finished runs."""
    env = dict(os.environ, MUJOCO_GL="disable")
    args = ["es.pop_size=4", "task.hidden=4", "es.max_steps=1500", "log.console=true", "parallel.workers=1",
            "es.seed=0,1"]
    first = subprocess.run([sys.executable, "-m", "mjvar.train", "-m", *args], cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr[-2000:]
    line = next(x for x in first.stdout.splitlines() if x.startswith("mjvar.train: sweep directory "))
    m = re.fullmatch(r"mjvar\.train: sweep directory (\S+); to resume it \(finished runs are skipped\): (.+)", line)
    assert m, line
    sweep, command = m.groups()
    assert re.fullmatch(r"outputs/multirun/\d{4}-\d\d-\d\d/\d\d-\d\d-\d\d-\d{6}", sweep)
    runs = sorted(p.name for p in (tmp_path / sweep).iterdir() if p.is_dir())
    assert runs == ["0_hopper_ea", "1_hopper_ea"]
    words = shlex.split(command)
    assert words == ["python", "-m", "mjvar.train", "-m", *args, f"hydra.sweep.dir={sweep}"]
    files = {r: _ours(tmp_path / sweep / r) for r in runs}
    again = subprocess.run([sys.executable, *words[1:]], cwd=tmp_path, env=env, capture_output=True, text=True,
                           timeout=300)
    assert again.returncode == 0, again.stderr[-2000:]
    for r in runs:
        assert f"{sweep}/{r}: already finished" in again.stdout
        assert _ours(tmp_path / sweep / r) == files[r]
    assert sorted(p.name for p in (tmp_path / "outputs" / "multirun").rglob("*_hopper_ea")) == runs   # no new folder


def test_a_presets_resume_command_is_the_command_itself():
    from mjvar.apps.cluster import resume_command
    argv = ["-m", "+experiment=posture", "scale=small", "task=hopper"]
    assert resume_command("outputs/experiments/posture_small", argv, fixed=True) == \
        "python -m mjvar.train -m +experiment=posture scale=small task=hopper"
    assert resume_command("out/a b", ["-m", "es.seed=0,1"]) == "python -m mjvar.train -m es.seed=0,1 'hydra.sweep.dir=out/a b'"
