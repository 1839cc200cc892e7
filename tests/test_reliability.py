"""Files a run reads back can never run code, and a damaged one is refused in one line.

Checkpoints and controller files are safetensors files (no pickle) whose one metadata
entry carries a SHA-256 of the whole file; mjvar 0.1's files are refused naming their
version, and `python -m mjvar.checkpoint convert` rewrites them with their content as it was.
"""
import hashlib
import json
import os
import pathlib
import pickle
import shutil
import subprocess
import sys

import numpy as np
import pytest
import safetensors.numpy
import torch

from mjvar.store.checkpoint import CheckpointError, Controller, load_checkpoint, load_controller, save_checkpoint, save_controller
from mjvar.policy import MLPPolicy, Normalizer
from mjvar.variations import NoiseConfig


def a_state():
    rng = np.random.default_rng(3)
    return {"config": {"task": "hopper", "noise": {"init": 0.1, "action_max": None}, "flag": True},
            "es": {"center": torch.tensor(rng.normal(size=7)), "rng_state": torch.ByteTensor([1, 2, 3]),
                   "pending_eps": None, "adam_t": 4},
            "normalizer": {"count": 3.0, "sum": rng.normal(size=5), "sumsq": np.abs(rng.normal(size=5))},
            "rng": np.random.default_rng(9).bit_generator.state, "best_posteval": -float("inf"),
            "generation": 12}


def test_a_checkpoint_round_trips_exactly_with_its_types(tmp_path):
    state = a_state()
    save_checkpoint(tmp_path / "c.pt", state)
    back = load_checkpoint(tmp_path / "c.pt")
    assert back["config"] == state["config"] and back["rng"] == state["rng"]
    assert back["best_posteval"] == -float("inf") and back["generation"] == 12
    assert isinstance(back["es"]["center"], torch.Tensor) and back["es"]["center"].dtype == torch.float64
    assert torch.equal(back["es"]["center"], state["es"]["center"])
    assert back["es"]["rng_state"].dtype == torch.uint8 and back["es"]["pending_eps"] is None
    assert isinstance(back["normalizer"]["sum"], np.ndarray)
    np.testing.assert_array_equal(back["normalizer"]["sum"], state["normalizer"]["sum"])


def assert_every_byte_flip_refused(good, load, error, flip=0x01):
    """Each single-byte change of the file `good`: `load` raises `error` in one line naming the file."""
    data = good.read_bytes()
    bad = good.with_name("bad" + good.suffix)
    for i in range(len(data)):
        b = bytearray(data)
        b[i] ^= flip
        bad.write_bytes(bytes(b))
        with pytest.raises(error) as err:
            load(bad)
        assert str(bad) in str(err.value) and "\n" not in str(err.value)


def test_every_single_byte_flip_in_a_checkpoint_is_refused_in_one_line(tmp_path):
    save_checkpoint(tmp_path / "c.pt", a_state())
    assert_every_byte_flip_refused(tmp_path / "c.pt", load_checkpoint, CheckpointError, flip=0x10)


@pytest.mark.parametrize("keep", [0, 10, 100, -1])
def test_a_truncated_checkpoint_is_refused(tmp_path, keep):
    save_checkpoint(tmp_path / "c.pt", a_state())
    data = (tmp_path / "c.pt").read_bytes()
    (tmp_path / "c.pt").write_bytes(data[:keep])
    with pytest.raises(CheckpointError, match="damaged or truncated|not an mjvar checkpoint"):
        load_checkpoint(tmp_path / "c.pt")


class _Payload:
    def __reduce__(self):
        return (os.system, (f"touch {self.path}",))


def test_a_pickle_planted_as_checkpoint_is_never_unpickled(tmp_path):
    planted = _Payload()
    planted.path = tmp_path / "pwned"
    (tmp_path / "checkpoint.pt").write_bytes(pickle.dumps(planted))
    with pytest.raises(CheckpointError, match="not an mjvar checkpoint"):
        load_checkpoint(tmp_path / "checkpoint.pt")
    torch.save({"x": planted}, tmp_path / "torch.pt")
    with pytest.raises(CheckpointError, match="not an mjvar checkpoint"):
        load_checkpoint(tmp_path / "torch.pt")
    assert not (tmp_path / "pwned").exists()


def test_a_checkpoint_holding_nan_is_refused_naming_the_entry(tmp_path):
    state = a_state()
    state["es"]["center"][2] = float("nan")
    save_checkpoint(tmp_path / "c.pt", state)
    with pytest.raises(CheckpointError, match=r"NaN or inf in es\.center"):
        load_checkpoint(tmp_path / "c.pt")


def a_controller():
    policy = MLPPolicy(15, 3, 8)
    return Controller(task="hopper", reward="ea", hidden=8, params=policy.init_params(np.random.default_rng(0)),
                      normalizer=Normalizer(15), noise=NoiseConfig(), meta={"posteval": 12.5})


def test_every_single_byte_flip_in_a_controller_file_is_refused_in_one_line(tmp_path):
    c = a_controller()
    save_controller(tmp_path / "best.npz", c)
    assert load_controller(tmp_path / "best.npz").meta == c.meta
    assert_every_byte_flip_refused(tmp_path / "best.npz", load_controller, ValueError)


def _tensors_and_metadata(path):
    data = path.read_bytes()
    header = json.loads(data[8:8 + int.from_bytes(data[:8], "little")])
    return safetensors.numpy.load(data), header["__metadata__"]


def test_a_controller_whose_numbers_were_changed_consistently_is_refused(tmp_path):
    c = a_controller()
    save_controller(tmp_path / "best.npz", c)
    tensors, metadata = _tensors_and_metadata(tmp_path / "best.npz")
    tensors["params"] = tensors["params"] + 1.0      # a rewritten tensor in a valid safetensors file
    (tmp_path / "forged.npz").write_bytes(safetensors.numpy.save(tensors))
    with pytest.raises(ValueError, match="carries no 'mjvar' header"):
        load_controller(tmp_path / "forged.npz")
    # and with the old header, its digest included, pasted on: it no longer matches
    (tmp_path / "pasted.npz").write_bytes(safetensors.numpy.save(tensors, metadata=metadata))
    with pytest.raises(ValueError, match="SHA-256 does not match"):
        load_controller(tmp_path / "pasted.npz")


def test_the_same_state_gives_the_same_bytes(tmp_path):
    # one metadata entry: safetensors writes several in no fixed order
    for name in ("a.pt", "b.pt"):
        save_checkpoint(tmp_path / name, a_state())
        save_controller(tmp_path / (name + ".npz"), a_controller())
    assert (tmp_path / "a.pt").read_bytes() == (tmp_path / "b.pt").read_bytes()
    assert (tmp_path / "a.pt.npz").read_bytes() == (tmp_path / "b.pt.npz").read_bytes()
    tensors, metadata = _tensors_and_metadata(tmp_path / "a.pt")
    assert list(metadata) == ["mjvar"] and "es.center" in tensors


# ---- mjvar 0.1's files: refused naming the version, converted with their content as it was ----
# tests/data/v1_run: a Hopper run of mjvar 0.1 (commit f375f64) stopped after 2 generations
# (task=hopper es.pop_size=4 task.hidden=4 es.max_steps=1000000), with that code's own digests
# of its ES centre and best controller's parameters
V1_RUN = pathlib.Path(__file__).resolve().parent / "data" / "v1_run"
V1_CENTRE = "3239ac31f870492d0e5e77daea6d69461ff684b4a7409b9c59b8c68c78b86daa"
V1_PARAMS = "9b5fc5841d11a4b985fa4cddcdae06530dc9c97d94a311942044388e6fdacdf7"


def _convert(*paths):
    return subprocess.run([sys.executable, "-m", "mjvar.checkpoint", "convert", *map(str, paths)],
                          capture_output=True, text=True, timeout=120)


def test_mjvar_0_1_files_are_refused_in_one_line_naming_their_version_and_the_converter():
    for name, load, version in [("checkpoint.pt", load_checkpoint, "MJVAR-CHECKPOINT-1"),
                                ("best.npz", load_controller, "mjvar-controller-1")]:
        with pytest.raises(ValueError) as err:
            load(V1_RUN / name)
        msg = str(err.value)
        assert "\n" not in msg and str(V1_RUN / name) in msg and version in msg, msg
        assert f"python -m mjvar.checkpoint convert {V1_RUN / name}" in msg, msg


def test_converted_0_1_files_hold_what_0_1_saved_and_the_run_resumes_as_if_never_converted(tmp_path):
    from mjvar.config import TrainConfig
    from mjvar.apps.train import train
    run = tmp_path / "run"
    shutil.copytree(V1_RUN, run)
    proc = _convert(run)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == [f"{run / 'best.npz'}: mjvar-controller-1 -> mjvar-controller-2",
                                        f"{run / 'checkpoint.pt'}: mjvar-checkpoint-1 -> mjvar-checkpoint-2"]
    state = load_checkpoint(run / "checkpoint.pt")
    assert hashlib.sha256(state["es"]["center"].numpy().tobytes()).hexdigest() == V1_CENTRE
    assert hashlib.sha256(load_controller(run / "best.npz").params.tobytes()).hexdigest() == V1_PARAMS
    before = {f.name: f.read_bytes() for f in run.iterdir()}
    again = _convert(run / "checkpoint.pt", run / "best.npz")        # already converted: left as it is
    assert again.returncode == 0 and again.stdout.count("already in this version's format") == 2, again
    assert {f.name: f.read_bytes() for f in run.iterdir()} == before
    # two more generations from the converted files = four from scratch in this version
    cfg = TrainConfig.from_dict(state["config"])
    assert train(cfg, run, stop_after=2)["generation"] == 4
    train(cfg, tmp_path / "fresh", stop_after=4)
    (rows, params, meta, centre, norm), fresh = _result(run), _result(tmp_path / "fresh")
    assert len(rows) == 4 and rows == fresh[0] and meta == fresh[2]   # every generation's row
    for got, want in zip((params, centre, norm), fresh[1:2] + fresh[3:]):
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("case", ["no_path", "missing", "not_mjvar", "damaged_0_1"])
def test_the_converter_refuses_bad_input_in_one_line_before_rewriting_anything(tmp_path, case):
    shutil.copytree(V1_RUN, tmp_path / "run")
    args, fragment = {
        "no_path": ([], "usage: python -m mjvar.checkpoint convert PATH"),
        "missing": ([tmp_path / "nope"], f"{tmp_path / 'nope'} does not exist"),
        "not_mjvar": ([tmp_path / "run", tmp_path / "run" / "run.json"], "neither an mjvar checkpoint"),
        "damaged_0_1": ([tmp_path / "run"], "damaged"),
    }[case]
    if case == "damaged_0_1":
        data = bytearray((tmp_path / "run" / "best.npz").read_bytes())
        data[200] ^= 1
        (tmp_path / "run" / "best.npz").write_bytes(bytes(data))
    before = {f.name: f.read_bytes() for f in (tmp_path / "run").iterdir()}
    proc = _convert(*args)
    lines = [x for x in proc.stderr.splitlines() if x.strip()]
    assert proc.returncode == 2 and len(lines) == 1 and fragment in lines[0], proc.stderr
    assert lines[0].startswith("mjvar.checkpoint: error:") and not proc.stdout
    assert {f.name: f.read_bytes() for f in (tmp_path / "run").iterdir()} == before


def test_resume_from_a_damaged_checkpoint_exits_2_with_one_line(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    save_checkpoint(run / "checkpoint.pt", a_state())
    data = bytearray((run / "checkpoint.pt").read_bytes())
    data[len(data) // 2] ^= 0xFF
    (run / "checkpoint.pt").write_bytes(bytes(data))
    env = dict(os.environ, MUJOCO_GL="disable")
    proc = subprocess.run([sys.executable, "-m", "mjvar.train", f"resume={run}"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    lines = [x for x in proc.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and "damaged or truncated" in lines[0] and str(run) in lines[0], proc.stderr


# ---- the kernel cache: no code is loaded from where someone else could have put it -----
# (a checkout's on-demand build; the subprocesses below set MJVAR_BUILD_KERNEL=1 so that
# they take it even where `pip install -e .` built the kernel in place)

def _kernel_path_in(folder, monkeypatch):
    from mjvar.kernel import native as _native
    monkeypatch.setenv("MJVAR_CACHE", str(folder))
    return _native


def test_a_cache_folder_others_can_write_is_refused(tmp_path, monkeypatch):
    folder = tmp_path / "open"
    folder.mkdir()
    folder.chmod(0o777)
    native = _kernel_path_in(folder, monkeypatch)
    with pytest.raises(RuntimeError, match=r"cache folder .*open is writable by others \(mode 777\).*MJVAR_CACHE"):
        native.cached_library()
    assert not list(folder.iterdir())   # nothing built there either


def test_a_planted_library_that_others_can_write_is_not_loaded(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    native = _kernel_path_in(folder, monkeypatch)
    path = native.cached_library()              # builds the real one
    path.chmod(0o666)
    with pytest.raises(RuntimeError, match="library .* is writable by others"):
        native.cached_library()


def test_a_library_through_a_symlink_is_not_loaded(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    native = _kernel_path_in(folder, monkeypatch)
    path = native.cached_library()
    real = tmp_path / "elsewhere.so"
    path.rename(real)
    path.symlink_to(real)
    with pytest.raises(RuntimeError, match="symbolic link"):
        native.cached_library()


@pytest.mark.skipif(os.geteuid() != 0, reason="handing a file to another user needs root")
def test_a_library_or_folder_of_another_user_is_not_loaded(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    native = _kernel_path_in(folder, monkeypatch)
    path = native.cached_library()
    os.chown(path, 12345, 12345)
    with pytest.raises(RuntimeError, match=r"belongs to uid 12345, not to you"):
        native.cached_library()
    os.chown(path, os.getuid(), os.getgid())
    os.chown(folder, 12345, 12345)
    with pytest.raises(RuntimeError, match=r"cache folder .* belongs to uid 12345"):
        native.cached_library()


# ---- the run log at resume --------------------------------------------------------------

def _rows(n):
    return [{"generation": g, "steps": 100 * g, "iv_steps": 0, "wall_s": 0.1 * g, "fitness_best": float(g)}
            for g in range(1, n + 1)]


def _log_with(tmp_path, text):
    from mjvar.store.runlog import RunLog
    (tmp_path / "progress.jsonl").write_text(text)
    return RunLog(tmp_path, {}, tensorboard=False, resume_generation=3)


def test_resume_drops_a_last_line_cut_short_by_a_kill(tmp_path):
    import json
    text = "".join(json.dumps(r) + "\n" for r in _rows(4)) + '{"generation": 5, "ste'
    log = _log_with(tmp_path, text)
    assert [r["generation"] for r in log.rows] == [1, 2, 3]
    assert [json.loads(x)["generation"] for x in (tmp_path / "progress.jsonl").read_text().splitlines()] == [1, 2, 3]
    log.close()


def test_resume_refuses_a_log_that_does_not_fit_its_checkpoint(tmp_path):
    import json
    from mjvar.store.runlog import RunLogError
    with pytest.raises(RunLogError, match="checkpoint is at generation 3"):
        _log_with(tmp_path, "".join(json.dumps(r) + "\n" for r in _rows(2)))
    with pytest.raises(RunLogError, match="line 2 is not JSON"):
        _log_with(tmp_path, '{"generation": 1}\nxx\n{"generation": 2}\n')


def test_a_killed_atomic_write_leaves_no_temporary_for_long(tmp_path):
    from mjvar.store.fileio import atomic_write
    from mjvar.store.runlog import RunLog
    (tmp_path / "checkpoint.pt.abc123.tmp").write_bytes(b"half")   # what kill -9 mid-write leaves
    (tmp_path / "notes.txt.tmp").write_bytes(b"not ours")
    log = RunLog(tmp_path, {}, tensorboard=False)
    assert not (tmp_path / "checkpoint.pt.abc123.tmp").exists() and (tmp_path / "notes.txt.tmp").exists()
    log.close()

    def crash(f):
        f.write(b"partial")
        raise OSError("disk full")
    (tmp_path / "x.json").write_bytes(b"old")
    with pytest.raises(OSError):
        atomic_write(tmp_path / "x.json", crash)
    assert (tmp_path / "x.json").read_bytes() == b"old" and not list(tmp_path.glob("x.json.*"))


# ---- one writer per run directory -------------------------------------------------------

def _cfg(*overrides):
    from hydra import compose, initialize_config_dir
    from mjvar.config import from_hydra
    import pathlib
    conf = pathlib.Path(__file__).resolve().parents[1] / "conf"
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        return from_hydra(compose("config", overrides=["es.pop_size=4", "task.hidden=4", "parallel.workers=1",
                                                       "log.console=false", "log.tensorboard=false",
                                                       *overrides]))


def test_a_second_writer_of_a_run_directory_is_refused_naming_the_first(tmp_path):
    from mjvar.store.fileio import RunDirBusy
    from mjvar.apps.train import Trainer
    first = Trainer(_cfg(), tmp_path)
    try:
        with pytest.raises(RunDirBusy, match=rf"being written by another mjvar run \(pid {os.getpid()}\)"):
            Trainer(_cfg(), tmp_path)
    finally:
        first.close()
    Trainer(_cfg(), tmp_path).close()   # free again once the first has closed


def test_the_cli_refuses_a_run_directory_in_use_before_writing_anything(tmp_path):
    from mjvar.store.fileio import RunDirLock
    run = tmp_path / "run"
    run.mkdir()
    held = RunDirLock(run)
    try:
        env = dict(os.environ, MUJOCO_GL="disable")
        proc = subprocess.run([sys.executable, "-m", "mjvar.train", f"hydra.run.dir={run}", "es.pop_size=4",
                               "task.hidden=4", "es.max_steps=2000"], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=120)
    finally:
        held.release()
    assert proc.returncode == 2
    lines = [x for x in proc.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and "being written by another mjvar run" in lines[0], proc.stderr
    assert not (run / "run.json").exists() and not (run / "progress.jsonl").exists()


def test_a_fresh_run_with_another_config_leaves_the_directory_as_it_was(tmp_path):
    from mjvar.store.checkpoint import CheckpointError
    from mjvar.apps.train import train
    train(_cfg(), tmp_path, stop_after=1, run_json=["es.pop_size=4"])
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    with pytest.raises(CheckpointError, match="written with another configuration"):
        train(_cfg("es.sigma=0.05"), tmp_path, stop_after=1, run_json=["es.sigma=0.05"])
    after = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    assert after == before      # run.json, checkpoint.pt and the log untouched


def test_two_default_run_directories_started_in_one_second_differ(monkeypatch):
    """Two starts 1 us apart within one second of the clock: the clock Hydra's `now`
    resolver reads is set to those two instants, so the case happens on every run."""
    import datetime as dt
    import hydra.core.utils
    import mjvar.config  # noqa: F401 (registers the schema config.yaml is composed onto)
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf
    conf = pathlib.Path(__file__).resolve().parents[1] / "conf"
    instants = iter([dt.datetime(2026, 1, 2, 3, 4, 5, 1), dt.datetime(2026, 1, 2, 3, 4, 5, 2)])

    class Clock(dt.datetime):
        @classmethod
        def now(cls, tz=None):
            return current

    monkeypatch.setattr(hydra.core.utils, "datetime", Clock)

    def dirs():   # what Hydra resolves for a run (and a sweep) started now
        with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
            cfg = compose("config", overrides=["task=ant", "reward=rl"], return_hydra_config=True)
        return OmegaConf.select(cfg, "hydra.run.dir"), OmegaConf.select(cfg, "hydra.sweep.dir")
    current = next(instants)
    first = dirs()
    current = next(instants)
    second = dirs()
    for a, b in zip(first, second):
        assert a != b and a.split("/")[:3] == b.split("/")[:3], (a, b)
    assert first[0] == "outputs/runs/2026-01-02/03-04-05-000001_ant_rl", first   # the clock is the one set
    assert first[1] == "outputs/multirun/2026-01-02/03-04-05-000001", first


def test_the_kernels_errors_are_one_line_exits_of_train(tmp_path):
    folder = tmp_path / "open"
    folder.mkdir()
    folder.chmod(0o777)
    env = dict(os.environ, MUJOCO_GL="disable", MJVAR_CACHE=str(folder), MJVAR_BUILD_KERNEL="1")
    proc = subprocess.run([sys.executable, "-m", "mjvar.train", f"hydra.run.dir={tmp_path / 'run'}", "es.pop_size=4",
                           "task.hidden=4", "es.max_steps=2000", "log.console=false"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    lines = [x for x in proc.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and "writable by others" in lines[0], proc.stderr


def test_a_full_disk_during_training_is_one_line_naming_the_file_and_resume(tmp_path):
    # a fake full disk: the run's checkpoint write fails with ENOSPC
    code = (
        "import errno, sys, mjvar.store.fileio as fio, mjvar.store.checkpoint as ck\n"
        "real = fio.atomic_write\n"
        "def full(path, fn):\n"
        "    if str(path).endswith('checkpoint.pt'):\n"
        "        raise OSError(errno.ENOSPC, 'No space left on device', str(path))\n"
        "    return real(path, fn)\n"
        "ck.atomic_write = full\n"
        "import runpy; sys.argv = ['mjvar.train'] + sys.argv[1:]\n"
        "runpy.run_module('mjvar.train', run_name='__main__')\n")
    run = tmp_path / "run"
    env = dict(os.environ, MUJOCO_GL="disable")
    proc = subprocess.run([sys.executable, "-c", code, f"hydra.run.dir={run}", "es.pop_size=4", "task.hidden=4",
                           "es.max_steps=3000", "log.console=false"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stderr
    lines = [x for x in proc.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and "No space left on device" in lines[0] and f"resume={run}" in lines[0], proc.stderr


def test_a_foreign_controller_in_a_run_directory_is_refused(tmp_path):
    import json
    from mjvar.evaluation.protocol import EvaluationError, check_run
    from mjvar.apps.train import train
    train(_cfg(), tmp_path / "run", stop_after=1, run_json=[])
    assert check_run(tmp_path / "run").task == "hopper"
    policy = MLPPolicy(28, 8, 4)
    ant = Controller(task="ant", reward="ea", hidden=4, params=policy.init_params(np.random.default_rng(0)),
                     normalizer=Normalizer(28), noise=NoiseConfig())
    save_controller(tmp_path / "run" / "best.npz", ant)
    with pytest.raises(EvaluationError, match=r"does not belong to its run directory.*'task.name': \('ant', 'hopper'\)"):
        check_run(tmp_path / "run")
    assert json.loads((tmp_path / "run" / "run.json").read_text())["task"]["name"] == "hopper"


# ---- kill -9 at any moment: the resumed run ends bit-identical ---------------------------

KILL_ARGS = ["es.pop_size=4", "task.hidden=4", "es.max_steps=40000", "log.checkpoint_every=1",
             "log.console=false", "parallel.workers=1"]


def _train_cli(*args):
    env = dict(os.environ, MUJOCO_GL="disable")
    return subprocess.Popen([sys.executable, "-m", "mjvar.train", *args], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _result(run):
    import json
    rows = [json.loads(x) for x in (run / "progress.jsonl").read_text().splitlines()]
    for r in rows:
        for k in ("wall_s", "steps_per_s"):   # wall-clock measurements, not results
            r.pop(k)
    best = load_controller(run / "best.npz")
    state = load_checkpoint(run / "checkpoint.pt")
    return rows, best.params, best.meta, state["es"]["center"].numpy(), state["normalizer"]["sum"]


@pytest.mark.slow
def test_kill_9_during_any_write_then_resume_gives_the_uninterrupted_run(tmp_path):
    import signal
    import time
    ref = tmp_path / "ref"
    p = _train_cli(f"hydra.run.dir={ref}", *KILL_ARGS)
    assert p.wait(timeout=300) == 0, p.stderr.read()
    run = tmp_path / "killed"
    rng = np.random.default_rng(0)
    resumes = 0
    p = _train_cli(f"hydra.run.dir={run}", *KILL_ARGS)
    # the first kill lands as soon as the first checkpoint is there, the run still going (its
    # last checkpoint is generations away): every run of the test kills and resumes at least once
    deadline = time.monotonic() + 300
    while not (run / "checkpoint.pt").exists() and p.poll() is None:
        assert time.monotonic() < deadline, "no checkpoint within 300 s"
        time.sleep(0.005)
    assert p.poll() is None, "the run ended before its first kill"
    for i in range(4):
        if i:   # the others at random moments: interpreter start is ~1.5 s, a kill can land anywhere after
            time.sleep(rng.uniform(1.5, 4.0))
        if p.poll() is not None:
            break
        p.send_signal(signal.SIGKILL)
        p.wait()
        if (run / "checkpoint.pt").exists():
            resumes += 1
            p = _train_cli(f"resume={run}")
        else:                                # killed before its first checkpoint: start it again
            p = _train_cli(f"hydra.run.dir={run}", *KILL_ARGS)
    assert p.wait(timeout=300) == 0, p.stderr.read()
    assert resumes >= 1
    a, b = _result(ref), _result(run)
    assert a[0] == b[0]                                   # every generation's row
    np.testing.assert_array_equal(a[1], b[1])             # the best controller
    assert a[2] == b[2]
    np.testing.assert_array_equal(a[3], b[3])             # the ES centre
    np.testing.assert_array_equal(a[4], b[4])             # the normaliser
    assert not list(run.glob("*.tmp"))
    # TensorBoard: one point per generation, as the uninterrupted run (the training's
    # event file is rebuilt from the kept rows at every resume)
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    steps = []
    for d in (ref, run):
        acc = EventAccumulator(str(d / "tb"), size_guidance={"scalars": 0})
        acc.Reload()
        steps.append([e.step for e in acc.Scalars("fitness/best")])
    assert steps[0] == steps[1] == [r["steps"] for r in a[0]]


def test_no_compiler_is_a_one_line_exit_of_train(tmp_path):
    env = dict(os.environ, MUJOCO_GL="disable", MJVAR_CACHE=str(tmp_path / "fresh"), PATH=str(tmp_path), CC="",
               MJVAR_BUILD_KERNEL="1")
    proc = subprocess.run([sys.executable, "-m", "mjvar.train", f"hydra.run.dir={tmp_path / 'run'}", "es.pop_size=4",
                           "task.hidden=4", "es.max_steps=2000"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    lines = [x for x in proc.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and "found no C compiler" in lines[0], proc.stderr


def test_a_full_disk_during_evaluation_is_one_line(tmp_path):
    from mjvar.apps.train import train
    train(_cfg(), tmp_path / "run", stop_after=1, run_json=[])
    code = (
        "import errno, sys, mjvar.apps.evaluate as ev, mjvar.evaluation.protocol as protocol\n"
        "def full(path, fn):\n"
        "    raise OSError(errno.ENOSPC, 'No space left on device', str(path))\n"
        "protocol.atomic_write = full\n"
        "sys.exit(ev.main(sys.argv[1:]))\n")
    env = dict(os.environ, MUJOCO_GL="disable")
    proc = subprocess.run([sys.executable, "-c", code, f"run={tmp_path / 'run'}", "episodes=2", "tensorboard=false"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1, proc.stderr
    lines = [x for x in proc.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and "No space left on device" in lines[0] and "evaluation.json" in lines[0], proc.stderr


@pytest.mark.parametrize("module,args", [
    ("mjvar.bench", ["task=hopper", "min_steps=100", "dm_steps=10"]),
    ("mjvar.fidelity", ["task=hopper", "seeds=1"]),
    ("mjvar.render", None),
    ("mjvar.evaluate", None),
])
def test_every_entry_point_ends_a_kernel_error_in_one_line(tmp_path, module, args):
    if args is None:   # render and evaluate need a run directory with a controller
        save_controller(tmp_path / "best.npz", a_controller())
        args = [f"run={tmp_path}"] + (["width=32", "height=32", "steps=2"] if module == "mjvar.render" else
                                      ["episodes=1", "tensorboard=false"])
    folder = tmp_path / "open"
    folder.mkdir()
    folder.chmod(0o777)
    env = dict(os.environ, MUJOCO_GL="egl" if module == "mjvar.render" else "disable", MJVAR_CACHE=str(folder),
               MJVAR_BUILD_KERNEL="1")
    proc = subprocess.run([sys.executable, "-m", module, *args], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    lines = [x for x in proc.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and lines[0].startswith(module + ":") and "writable by others" in lines[0], proc.stderr
