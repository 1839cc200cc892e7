"""Hostile input, round 3 (issue 21): every case here ended in a traceback, ran compute
before it was refused, was silently accepted, or damaged an existing run. Each must now
be one line naming what was wrong and what is allowed, exit status 2, before any compute,
with nothing written (an existing run's files byte-identical afterwards).

Entry points run as subprocesses, as a user runs them; one tiny real Hopper run is
trained once for the module and copied by the tests that need a run directory."""
import copy
import json
import os
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest
import safetensors.numpy

from mjvar.store.checkpoint import META_KEY, _sealed, _unsealed, load_controller, save_controller

REPO = pathlib.Path(__file__).resolve().parents[1]
TINY = ["es.pop_size=4", "task.hidden=4", "es.max_steps=2000", "log.console=false", "parallel.workers=1",
        "log.tensorboard=false"]


def run_cli(module, *args, cwd=None, timeout=300):
    """(returncode, the stderr lines that are not blank, stdout)."""
    env = dict(os.environ, MUJOCO_GL="disable")
    env.pop("HYDRA_FULL_ERROR", None)
    proc = subprocess.Popen([sys.executable, "-m", module, *map(str, args)], cwd=cwd or REPO, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, [ln for ln in err.splitlines() if ln.strip()], out


def assert_one_line(rc, lines, *fragments, prog=None):
    assert rc == 2, "\n".join(lines)
    assert len(lines) == 1, "\n".join(lines)
    assert "Traceback" not in lines[0]
    if prog:
        assert lines[0].startswith(prog + ":"), lines[0]
    for f in fragments:
        assert f in lines[0], f"{f!r} missing from {lines[0]!r}"


def snapshot(folder: pathlib.Path) -> dict:
    """Every file below `folder` (relative path -> bytes) and every directory."""
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None)
            for p in sorted(folder.rglob("*"))}


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A real run directory as `python -m mjvar.train` leaves it (with .hydra/ and its log)."""
    run = tmp_path_factory.mktemp("hostile") / "run"
    rc, lines, _ = run_cli("mjvar.train", f"hydra.run.dir={run}", *TINY)
    assert rc == 0, "\n".join(lines)
    assert (run / ".hydra" / "config.yaml").is_file() and (run / "best.npz").is_file()
    return run


@pytest.fixture
def run_copy(trained, tmp_path):
    dst = tmp_path / "run"
    shutil.copytree(trained, dst)
    return dst


# ---- 1. a refused start leaves an existing run as it was -----------------------------------------

def test_item01_a_refused_start_leaves_an_existing_run_byte_identical(run_copy):
    before = snapshot(run_copy)
    rc, lines, _ = run_cli("mjvar.train", "es.sigma=0.5", f"hydra.run.dir={run_copy}", *TINY)
    assert_one_line(rc, lines, "checkpoint.pt was written with another configuration", "es.sigma differ", "resume=")
    assert snapshot(run_copy) == before     # .hydra/config.yaml, hydra.yaml, overrides.yaml, the log


def test_item01_a_busy_run_directory_is_refused_before_hydra_writes_into_it(run_copy):
    from mjvar.store.fileio import RunDirLock
    before = snapshot(run_copy)
    held = RunDirLock(run_copy)
    try:
        before = snapshot(run_copy)
        rc, lines, _ = run_cli("mjvar.train", f"hydra.run.dir={run_copy}", *TINY)
    finally:
        held.release()
    assert_one_line(rc, lines, "being written by another mjvar run", str(os.getpid()))
    assert snapshot(run_copy) == before


def test_item01_a_damaged_checkpoint_in_the_run_directory_is_refused_before_writing(run_copy):
    data = bytearray((run_copy / "checkpoint.pt").read_bytes())
    data[100] ^= 1
    (run_copy / "checkpoint.pt").write_bytes(bytes(data))
    before = snapshot(run_copy)
    rc, lines, _ = run_cli("mjvar.train", f"hydra.run.dir={run_copy}", *TINY)
    assert_one_line(rc, lines, "checkpoint.pt", "damaged")
    assert snapshot(run_copy) == before


# ---- 2. every job of a sweep is validated before job 0 runs ----------------------------------------

@pytest.mark.parametrize("sweep,fragments", [
    ("es.sigma=0.02,-1", ["es.sigma=-1", "> 0", "job 1"]),
    ("es.sigma=0.02,abc", ["es.sigma='abc'", "number", "job 1"]),
    ("task=hopper,ant es.pop_size=4,5", ["es.pop_size=5", "even"]),
])
def test_item02_a_bad_value_in_a_sweep_list_stops_before_any_job_runs(tmp_path, sweep, fragments):
    sweep_dir = tmp_path / "sweep"
    rc, lines, out = run_cli("mjvar.train", "-m", *sweep.split(), f"hydra.sweep.dir={sweep_dir}",
                             *[a for a in TINY if not a.startswith("es.pop_size")] +
                             ([] if "pop_size" in sweep else ["es.pop_size=4"]), cwd=tmp_path)
    assert_one_line(rc, lines, *fragments, prog="mjvar.train")
    assert not sweep_dir.exists() and not (tmp_path / "outputs").exists(), out


def test_item02_the_preflight_sees_the_configs_the_jobs_get():
    """The jobs the up-front check expands (sweeper params of the presets and the command
    line's sweeps) are Hydra's own, and each composed config is the one its job gets."""
    from hydra import compose, initialize_config_dir
    from mjvar.config import from_hydra
    from mjvar.apps.preflight import train_jobs
    args = ["+experiment=posture", "scale=small", "task=hopper,ant", "es.sigma=0.03,0.05", "es.pop_size=4",
            "hydra.sweep.subdir=${hydra.job.num}"]
    jobs = train_jobs(args, multirun=True)
    # the preset's reward ea,rl x noise.init 0.1,0.03 x 5 seeds; the line's task (replacing the
    # preset's five) x es.sigma
    assert len(jobs) == 2 * 2 * 5 * 2 * 2
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        for job in jobs[::7]:
            assert from_hydra(compose("config", overrides=list(job.overrides))) == job.config
    assert {(j.config.task.name, j.config.reward.name, j.config.noise.init, j.config.es.seed, j.config.es.sigma)
            for j in jobs} == {(t, r, i, s, g) for t in ("hopper", "ant") for r in ("ea", "rl")
                               for i in (0.1, 0.03) for s in range(5) for g in (0.03, 0.05)}
    assert all(j.config.es.max_steps == 5_000_000 for j in jobs)     # scale=small


# ---- 3 and 13. unknown keys, with or without +; Hydra's multi-line errors -------------------------

@pytest.mark.parametrize("override,fragments", [
    ("+foo=1", ["unknown key 'foo'", "allowed"]),
    ("+es.bogus=1", ["unknown key 'es.bogus'", "es.sigma"]),
    ("+es.sigmaa=0.1", ["unknown key 'es.sigmaa'", "es.sigma"]),
    ("++foo=1", ["unknown key 'foo'"]),
    ("foo=1", ["unknown key 'foo'", "allowed"]),
    ("es.bogus=1", ["unknown key 'es.bogus'", "es.sigma"]),
    ("+es.sigma=0.1", ["es.sigma", "already"]),
    ("noise.schedule=fïxéd☃", ["noise.schedule=fïxéd☃", "quote"]),
    ("noise.schedule='fïxéd☃'", ["noise.schedule='fïxéd☃'", "fixed", "inc_episode"]),
    ("es.sigma=[1,2", ["es.sigma=[1,2"]),
    ("task.name=☃", ["task.name=☃"]),
    ("es=3", ["es=3"]),
    ("~es.sigma", ["es.sigma"]),
])
def test_item03_13_bad_overrides_are_one_line_and_exit_2(tmp_path, override, fragments):
    run = tmp_path / "run"
    rc, lines, _ = run_cli("mjvar.train", override, f"hydra.run.dir={run}", *TINY, cwd=tmp_path)
    assert_one_line(rc, lines, *fragments, prog="mjvar.train")
    assert not run.exists() and not (tmp_path / "outputs").exists()


def test_item03_unknown_keys_are_refused_by_cfg_job_too(tmp_path):
    rc, lines, _ = run_cli("mjvar.train", "--cfg", "job", "+es.bogus=1", cwd=tmp_path)
    assert_one_line(rc, lines, "unknown key 'es.bogus'")


# ---- 4 and 12. the Gymnasium adapter -----------------------------------------------------------

@pytest.mark.parametrize("mode", ["human", "rgb_array_list", "depth_array", 3])
def test_item04_gymnasium_make_refuses_render_modes_other_than_none_and_rgb_array(mode):
    gymnasium = pytest.importorskip("gymnasium")
    import mjvar.gym  # noqa: F401
    with pytest.raises(ValueError, match=r"render_mode=.* is not allowed; allowed: None, 'rgb_array'"):
        gymnasium.make("mjvar/Hopper-v0", render_mode=mode)


def test_item12_a_gymnasium_env_deep_copies_into_an_independent_identical_env():
    gymnasium = pytest.importorskip("gymnasium")
    import mjvar.gym  # noqa: F401
    env = gymnasium.make("mjvar/Hopper-v0", action_noise=0.05)
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(3):
        env.step(rng.uniform(-0.2, 0.2, 3))
    twin = copy.deepcopy(env)
    assert twin.unwrapped.dm_env.physics is not env.unwrapped.dm_env.physics
    for x in rng.uniform(-0.2, 0.2, (20, 3)):    # the same actions: the same steps (the task's
        a, b = env.step(x), twin.step(x)         # action noise included: its generator is copied)
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1:4] == b[1:4]
        if a[2] or a[3]:
            break
    t = env.unwrapped.dm_env.physics.data.time
    twin.reset(seed=9)       # independent: a reset of the copy leaves the original where it was
    assert env.unwrapped.dm_env.physics.data.time == t > 0
    env.close(), twin.close()


# ---- 5 and 11. controller files: non-finite numbers, forged headers -----------------------------

def _forge(path, header_text, params, norm):
    """A controller file of these parts, sealed with a valid SHA-256 when the header is a JSON
    object (a header that is not one has no place for the digest: written as it is)."""
    tensors = {"params": params, **{f"normalizer.{k}": np.asarray(v) for k, v in norm.items()}}
    try:
        header = json.loads(header_text)
    except ValueError:
        header = None
    path.write_bytes(_sealed(tensors, header) if isinstance(header, dict) else
                     safetensors.numpy.save(tensors, metadata={META_KEY: header_text}))


def _parts(good):
    header, tensors = _unsealed(good.read_bytes(), str(good))
    norm = {k.split(".", 1)[1]: v for k, v in tensors.items() if k.startswith("normalizer.")}
    return header, tensors["params"], norm


def _forged(trained, tmp_path, change):
    header, params, norm = _parts(trained / "best.npz")
    header, params, norm, text = change(header, params, norm)
    path = tmp_path / "forged.npz"
    _forge(path, text if text is not None else json.dumps(header), params, norm)
    return path


def _nan_params(h, p, n):
    return h, np.full_like(p, np.nan), n, None


def _inf_norm(h, p, n):
    n = dict(n)
    n["sum"] = np.full_like(n["sum"], np.inf)
    return h, p, n, None


def _with(**changes):
    def change(h, p, n):
        h = dict(h)
        for k, v in changes.items():
            if v is _DROP:
                h.pop(k)
            else:
                h[k] = v
        return h, p, n, None
    return change


_DROP = object()
FORGERIES = {
    "all_nan_params": (_nan_params, ["params", "NaN or inf"]),
    "inf_normaliser": (_inf_norm, ["normaliser", "NaN or inf"]),
    "header_a_json_list": (lambda h, p, n: (h, p, n, "[1, 2]"), ["header", "JSON object"]),
    "header_not_json": (lambda h, p, n: (h, p, n, "{nope"), ["header"]),
    "noise_extra_key": (_with(noise={"init": 0.1, "init_dist": "uniform", "action": 0.01, "schedule": "fixed",
                                     "action_max": None, "evil": 1}), ["noise", "'evil'"]),
    "noise_a_list": (_with(noise=[1, 2]), ["noise"]),
    "noise_bad_value": (_with(noise={"init": -1.0}), ["noise.init=-1.0"]),
    "unknown_task": (_with(task="nope"), ["task", "'nope'", "hopper"]),
    "reward_a_number": (_with(reward=3), ["reward", "3"]),
    "hidden_a_string": (_with(hidden="many"), ["hidden", "'many'"]),
    "hidden_zero": (_with(hidden=0), ["hidden", "0"]),
    "meta_a_list": (_with(meta=[1]), ["meta"]),
    "no_task": (_with(task=_DROP), ["task"]),
    "params_2d": (lambda h, p, n: (h, p.reshape(1, -1), n, None), ["params", "shape"]),
    "normaliser_wrong_size": (lambda h, p, n: (h, p, {k: (v[:3] if np.ndim(v) else v) for k, v in n.items()}, None),
                              ["normaliser"]),
}


@pytest.mark.parametrize("case", FORGERIES)
def test_item05_11_a_forged_controller_with_a_valid_digest_is_refused_in_one_line(trained, tmp_path, case):
    change, fragments = FORGERIES[case]
    path = _forged(trained, tmp_path, change)
    with pytest.raises(ValueError) as err:
        load_controller(path)
    msg = str(err.value)
    assert "\n" not in msg and str(path) in msg, msg
    for f in fragments:
        assert f in msg, f"{f!r} missing from {msg!r}"


def test_item05_evaluate_refuses_an_all_nan_controller_before_any_episode(run_copy):
    header, params, norm = _parts(run_copy / "best.npz")
    _forge(run_copy / "best.npz", json.dumps(header), np.full_like(params, np.nan), norm)
    rc, lines, _ = run_cli("mjvar.evaluate", f"run={run_copy}", "workers=1")
    assert_one_line(rc, lines, "best.npz", "NaN or inf", prog="mjvar.evaluate")
    assert not (run_copy / "evaluation.json").exists()


@pytest.mark.parametrize("case", ["header_a_json_list", "noise_extra_key"])
def test_item11_render_and_bench_refuse_a_forged_header_in_one_line(trained, tmp_path, case):
    path = _forged(trained, tmp_path, FORGERIES[case][0])
    rc, lines, _ = run_cli("mjvar.render", f"controller={path}", "steps=2", "width=32", "height=32")
    assert_one_line(rc, lines, str(path), prog="mjvar.render")
    rc, lines, _ = run_cli("mjvar.bench", "task=hopper", f"controller={path}", "min_steps=10", "dm_steps=10")
    assert_one_line(rc, lines, str(path), prog="mjvar.bench")


# ---- 6. resume checks the run's own files --------------------------------------------------------

@pytest.mark.parametrize("run_json,fragments", [
    ('{"task": "nope"}', ["run.json", "task", "'nope'", "'hopper'"]),
    ("not json", ["run.json", "not JSON"]),
    ("[1, 2]", ["run.json", "JSON object"]),
])
def test_item06_resume_refuses_a_run_json_that_disagrees_with_its_checkpoint(run_copy, tmp_path, run_json, fragments):
    d = json.loads((run_copy / "run.json").read_text())
    if run_json.startswith('{"task"'):
        d["task"] = "nope"
        (run_copy / "run.json").write_text(json.dumps(d))
    else:
        (run_copy / "run.json").write_text(run_json)
    before = snapshot(run_copy)
    rc, lines, _ = run_cli("mjvar.train", f"resume={run_copy}", cwd=tmp_path)
    assert_one_line(rc, lines, *fragments, prog="mjvar.train")
    assert snapshot(run_copy) == before
    assert not (tmp_path / "outputs").exists()


# ---- 7, 8, 9. output paths are checked before any work --------------------------------------------

@pytest.mark.parametrize("args", [["hydra.run.dir=/proc/x/y"], ["-m", "hydra.sweep.dir=/proc/x", "es.seed=0,1"]])
def test_item07_train_refuses_an_output_directory_it_cannot_create(tmp_path, args):
    rc, lines, _ = run_cli("mjvar.train", *args, *TINY, cwd=tmp_path)
    assert_one_line(rc, lines, "/proc/x", "cannot", prog="mjvar.train")


def test_item08_render_refuses_an_output_it_cannot_write_before_rendering(trained, tmp_path):
    rc, lines, _ = run_cli("mjvar.render", f"controller={trained / 'best.npz'}", "out=/proc/x.mp4",
                           "width=32", "height=32")
    assert_one_line(rc, lines, "out=/proc/x.mp4", "cannot", prog="mjvar.render")
    rc, lines, _ = run_cli("mjvar.render", f"controller={trained / 'best.npz'}", "out=/proc/x/y/v.mp4")
    assert_one_line(rc, lines, "/proc/x/y", "cannot", prog="mjvar.render")


def test_item09_bench_refuses_an_output_it_cannot_write_before_benchmarking(tmp_path):
    rc, lines, out = run_cli("mjvar.bench", "task=hopper", "out=/proc/x.json", "min_steps=100000000")
    assert_one_line(rc, lines, "out=/proc/x.json", "cannot", prog="mjvar.bench")
    assert "steps/s" not in out


# ---- 10. bench controller=<not a controller> -----------------------------------------------------

def test_item10_bench_refuses_a_file_that_is_not_a_controller_in_one_line(tmp_path, trained):
    text = tmp_path / "notes.txt"
    text.write_text("hello\n")
    rc, lines, _ = run_cli("mjvar.bench", "task=hopper", f"controller={text}")
    assert_one_line(rc, lines, str(text), "expected an mjvar controller", prog="mjvar.bench")
    rc, lines, _ = run_cli("mjvar.bench", "task=ant", f"controller={trained / 'best.npz'}")
    assert_one_line(rc, lines, "hopper controller", "task=ant", prog="mjvar.bench")


# ---- 14. evaluate names the file that is broken ---------------------------------------------------

@pytest.mark.parametrize("text,fragments", [("{broken", ["run.json", "not JSON"]), ("[]", ["run.json", "JSON object"])])
def test_item14_evaluate_blames_run_json_not_an_intact_best_npz(run_copy, text, fragments):
    (run_copy / "run.json").write_text(text)
    rc, lines, _ = run_cli("mjvar.evaluate", f"run={run_copy}", "workers=1")
    assert_one_line(rc, lines, str(run_copy / "run.json"), *fragments, prog="mjvar.evaluate")
    assert "best.npz" not in lines[0]


def test_two_jobs_of_a_sweep_writing_one_directory_are_refused_before_any_starts(tmp_path):
    from mjvar.apps.preflight import train_jobs
    with pytest.raises(ValueError, match=r"jobs 0 and 1 of the sweep would both write .*same"):
        train_jobs(["es.seed=0,1", "es.pop_size=4", f"hydra.sweep.dir={tmp_path}", "hydra.sweep.subdir=same"],
                   multirun=True)
    assert list(tmp_path.iterdir()) == []


def test_a_configuration_read_back_is_held_to_the_rules_of_a_fresh_one():
    from hydra import compose, initialize_config_dir
    from mjvar.config import TrainConfig, from_hydra
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        cfg = from_hydra(compose("config", overrides=["task=ant", "noise=inc_ep055", "es.seed=4"]))
    assert TrainConfig.from_dict(cfg.to_dict()) == cfg
    bad = cfg.to_dict()
    bad["es"]["sigma"] = -1.0
    with pytest.raises(ValueError, match="es.sigma"):
        TrainConfig.from_dict(bad)
    bad = cfg.to_dict()
    bad["es"]["bogus"] = 1            # held to the schema: no key it does not have
    with pytest.raises(ValueError, match="bogus"):
        TrainConfig.from_dict(bad)
    bad = cfg.to_dict()
    bad["log"]["console"] = "maybe"   # nor a value of another type
    with pytest.raises(ValueError, match="log.console"):
        TrainConfig.from_dict(bad)
    with pytest.raises(ValueError, match="format 'mjvar-run-9'.*mjvar-run-2"):
        TrainConfig.from_dict({**cfg.to_dict(), "format": "mjvar-run-9"})
