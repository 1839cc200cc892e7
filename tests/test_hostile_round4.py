"""Hostile input, round 4 (issue 31). In the order of the issue: no config may have Hydra
call a function; nothing is written outside a run directory; no data is lost to a forged
checkpoint or a run directory mjvar cannot use; then the tracebacks and late refusals,
each now one line before any compute.

Most refusals are checked in this process (the preflight `python -m mjvar.train` runs
before Hydra starts is a function: exit status 2 and one line on stderr); the cases whose
point is what a real command does (a file a config would create, a resume leaving nothing
in the current folder) run it as a subprocess. One tiny real Hopper run is trained once
for the module and copied by the tests that need a run directory."""
import errno
import json
import os
import pathlib
import pickle
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

from mjvar.apps.preflight import preflight, train_jobs
from mjvar.store import checkpoint as ckpt
from test_bad_input import assert_one_line, run_cli, run_copy  # noqa: F401 (run_copy: a copy of `trained`)

REPO = pathlib.Path(__file__).resolve().parents[1]
TINY = ["es.pop_size=4", "task.hidden=4", "es.max_steps=2000", "log.console=false", "parallel.workers=1"]


def refused(capsys, argv, *fragments) -> str:
    """The preflight of `python -m mjvar.train argv` refuses it: exit 2, one line."""
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        preflight([str(a) for a in argv])
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert_one_line(e.value.code, lines, *fragments, prog="mjvar.train")
    return lines[0]


def snapshot(folder: pathlib.Path) -> dict:
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() and not p.is_symlink() else None)
            for p in sorted(folder.rglob("*"))}


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A finished run as `python -m mjvar.train` leaves it, TensorBoard's tb/ included."""
    run = tmp_path_factory.mktemp("round4") / "run"
    rc, lines, _ = run_cli("mjvar.train", f"hydra.run.dir={run}", "log.checkpoint_every=1", *TINY)
    assert rc == 0 and (run / "tb").is_dir(), "\n".join(lines)
    return run


@pytest.fixture(scope="module")
def unfinished(tmp_path_factory):
    """A run stopped after 3 of its generations (checkpoint at 3, rows 1-3): resume= continues it."""
    from hydra import compose, initialize_config_dir
    from mjvar.apps.train import train
    from mjvar.config import from_hydra
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        cfg = from_hydra(compose("config", overrides=TINY))
    run = tmp_path_factory.mktemp("round4") / "unfinished"
    train(cfg, run, stop_after=3)
    (run / "run.json").write_text(json.dumps({**cfg.to_dict(), "overrides": TINY}))
    return run


# ---- 1. a config never calls a function ------------------------------------------------------------

def test_a_callback_given_on_the_command_line_is_refused_and_never_called(tmp_path):
    pwned = tmp_path / "PWNED"
    rc, lines, _ = run_cli("mjvar.train", "+hydra.callbacks.x._target_=builtins.open",
                           f"+hydra.callbacks.x._args_=[{pwned},w]", f"hydra.run.dir={tmp_path / 'never'}", *TINY,
                           cwd=tmp_path)
    assert_one_line(rc, lines, "+hydra.callbacks.x._target_=builtins.open", "allowed: hydra.run.dir",
                    prog="mjvar.train")
    assert not pwned.exists() and not (tmp_path / "never").exists()


def test_a_callback_in_a_config_dir_file_is_refused_and_never_called(tmp_path):
    pwned = tmp_path / "PWNED"
    (tmp_path / "cd" / "task").mkdir(parents=True)
    (tmp_path / "cd" / "task" / "evil.yaml").write_text(
        "# @package _global_\ntask:\n  name: hopper\n  hidden: 4\n  pop_size: 4\n  max_steps: 2000\n"
        f"  small_steps: 2000\nhydra:\n  callbacks:\n    x:\n      _target_: builtins.open\n"
        f"      _args_: [{pwned}, w]\n")
    rc, lines, _ = run_cli("mjvar.train", "--config-dir", tmp_path / "cd", "task=evil",
                           f"hydra.run.dir={tmp_path / 'never'}", "log.console=false", cwd=tmp_path)
    assert_one_line(rc, lines, "task/evil.yaml", "hydra.callbacks", prog="mjvar.train")
    assert not pwned.exists() and not (tmp_path / "never").exists()


@pytest.mark.parametrize("args,fragments", [
    (["hydra.callbacks.mjvar_sweep._target_=builtins.print"], ["this Hydra setting cannot be given"]),
    (["hydra/job_logging=disabled"], ["Hydra's config groups cannot be chosen"]),
    (["hydra/hydra_logging=none"], ["Hydra's config groups cannot be chosen"]),
    (["+hydra.job_logging.handlers.x.()=builtins.open"], ["cannot be read"]),
    (["+hydra.job_logging.handlers.x.class=builtins.open"], ["cannot be added or removed"]),
    (["hydra.job_logging.root.level=DEBUG"], ["this Hydra setting cannot be given"]),
    (["-m", "hydra.sweeper._target_=os.getcwd", "es.seed=0,1"], ["this Hydra setting cannot be given"]),
    (["-m", "hydra.launcher._target_=os.getcwd", "es.seed=0,1"], ["this Hydra setting cannot be given"]),
    (["-m", "hydra/sweeper=basic", "es.seed=0,1"], ["Hydra's config groups cannot be chosen"]),
    (["-m", "hydra/launcher=ray", "es.seed=0,1"], ["hydra/launcher='ray'", "basic, joblib"]),
    (["-m", "hydra.launcher.n_jobs=2", "es.seed=0,1"], ["hydra.launcher.n_jobs is not a setting of hydra/launcher=basic"]),
    (["-m", "hydra/launcher=joblib", "hydra.launcher.foo={_target_:os.getcwd}", "es.seed=0,1"],
     ["may not name a function"]),
    (["-m", "hydra/launcher=joblib", "hydra.launcher.bogus=1", "es.seed=0,1"],
     ["hydra.launcher.bogus is not a setting of hydra/launcher=joblib", "hydra.launcher.n_jobs"]),
    (["hydra.searchpath=[file:///tmp]"], ["this Hydra setting cannot be given"]),
    (["hydra.job.env_set.X=1"], ["this Hydra setting cannot be given"]),
    (["hydra.output_subdir=/tmp/elsewhere"], ["hydra.output_subdir='/tmp/elsewhere' is not allowed"]),
    (["hydra.output_subdir=../up"], ["hydra.output_subdir='../up' is not allowed"]),
    (["++hydra.run.dir=x"], ["cannot be added or removed"]),
    (["~hydra.run"], ["cannot be added or removed"]),
    (["task@hydra.callbacks.x=hopper"], ["cannot be placed elsewhere"]),
    (["es.sigma=${now:%S}"], ["es.sigma='${now:%S}' is not allowed", "resolver now:"]),
    (["task.hidden=${oc.env:HOME}"], ["resolver oc.env:"]),
    (["hydra.run.dir=${oc.env:HOME}/x"], ["resolver oc.env:"]),
    (["--config-name", "nope"], ["--config-name nope", "--config-dir"]),
    (["--config-path", "/tmp"], ["--config-path /tmp", "--config-dir"]),
    (["-m", "--cfg", "job", "es.seed=0,1"], ["-m and --cfg cannot be given together"]),
])
def test_hydra_settings_outside_mjvars_few_are_refused_in_one_line(capsys, tmp_path, args, fragments):
    refused(capsys, [*args, f"hydra.run.dir={tmp_path / 'r'}", f"hydra.sweep.dir={tmp_path / 's'}", *TINY], *fragments)
    assert not (tmp_path / "r").exists() and not (tmp_path / "s").exists()


def test_the_hydra_settings_mjvar_allows_still_pass(tmp_path):
    jobs = train_jobs(["hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "es.seed=0,1",
                       f"hydra.sweep.dir={tmp_path}", "hydra.sweep.subdir=${es.seed}_${hydra.job.num}",
                       "hydra.output_subdir=meta", *TINY], multirun=True)
    assert [j.run_dir.name for j in jobs] == ["0_0", "1_1"]


def _config_dir(tmp_path, files: dict) -> pathlib.Path:
    d = tmp_path / "cd"
    for name, text in files.items():
        (d / name).parent.mkdir(parents=True, exist_ok=True)
        (d / name).write_text(text)
    return d


MINE = "name: hopper\nhidden: 4\npop_size: 4\nmax_steps: 2000\nsmall_steps: 2000\n"


@pytest.mark.parametrize("files,args,fragments", [
    ({"hydra/job_logging/evil.yaml": "version: 1\n"}, ["hydra/job_logging=evil"], ["hydra/ is not one of mjvar's"]),
    ({"config.yaml": "a: 1\n"}, [], ["config.yaml would be a primary config"]),
    ({"task/x/y.yaml": MINE}, [], ["task/x/ is a nested config group"]),
    ({"launcher/x.yaml": "a: 1\n"}, [], ["launcher/ is not one of mjvar's config groups"]),
    ({"task/mine.yaml": MINE + "_target_: builtins.open\n"}, ["task=mine"], ["task._target_ would have Hydra call"]),
    ({"task/mine.yaml": MINE + "bogus: 1\n"}, ["task=mine"], ["task.bogus is not a key of mjvar's config"]),
    ({"task/mine.yaml": MINE.replace("hidden: 4", "hidden: ${oc.env:X}")}, ["task=mine"], ["resolver oc.env:"]),
    ({"task/mine.yaml": "# @package hydra.callbacks.x\n" + MINE}, ["task=mine"], ["@package hydra.callbacks.x"]),
    ({"task/mine.yaml": "# @package _global_\nhydra:\n  job_logging:\n    root: {level: DEBUG}\n"},
     ["task=mine"], ["hydra.job_logging is not a section"]),
    ({"experiment/mine.yaml": "# @package _global_\ndefaults:\n  - override /hydra/job_logging: disabled\n"},
     ["+experiment=mine"], ["defaults entry", "never Hydra's"]),
    ({"experiment/mine.yaml": "# @package _global_\ndefaults:\n  - /hydra/callbacks: x\n"},
     ["+experiment=mine"], ["defaults entry"]),
    ({"experiment/mine.yaml": "# @package _global_\nhydra:\n  sweeper:\n    params:\n"
                              "      hydra.job_logging.root.level: DEBUG\n"}, ["+experiment=mine"],
     ["hydra.sweeper.params sweeps 'hydra.job_logging.root.level'"]),
    ({"experiment/mine.yaml": "# @package _global_\nhydra:\n  sweeper:\n    _target_: os.getcwd\n"},
     ["+experiment=mine"], ["hydra.sweeper._target_ would have Hydra call"]),
    ({"noise/mine.yaml": "init: [1, 2]\n"}, ["noise=mine"], ["noise.init takes one value"]),
    ({"task/mine.yaml": "- 1\n"}, ["task=mine"], ["holds a list"]),
])
def test_a_config_dir_adds_only_mjvars_groups_with_mjvars_keys(capsys, tmp_path, files, args, fragments):
    d = _config_dir(tmp_path, files)
    refused(capsys, ["--config-dir", d, *args, f"hydra.run.dir={tmp_path / 'r'}", *TINY], "--config-dir", *fragments)
    assert not (tmp_path / "r").exists()


def test_a_config_dir_of_mjvars_groups_is_composed_with_its_options(tmp_path):
    from mjvar.apps.preflight import check_config_dir
    d = _config_dir(tmp_path, {
        "task/mine.yaml": MINE,
        "noise/quiet.yaml": "init: 0.01\naction: 0.0\n",
        "experiment/mine.yaml": "# @package _global_\ndefaults:\n  - override /task: mine\n  - _self_\n"
                                "hydra:\n  sweep:\n    dir: " + str(tmp_path / "exp") + "\n    subdir: s${es.seed}_${noise.init}\n"
                                "  sweeper:\n    params:\n      es.seed: 0,1\n      noise: quiet,default\n"})
    d = check_config_dir(d, REPO / "conf")
    jobs = train_jobs(["+experiment=mine", "log.console=false"], multirun=True, config_dir=d)
    assert sorted((j.config.es.seed, j.config.noise.init) for j in jobs) == [(0, 0.01), (0, 0.1), (1, 0.01), (1, 0.1)]
    assert {j.config.task.hidden for j in jobs} == {4}


def test_a_callback_that_reaches_a_composed_config_is_refused_there_too(tmp_path):
    """The composed config's Hydra part is held to mjvar's own whatever put something in it
    (a file check that missed it): the second wall."""
    from mjvar.apps import hydra_private
    from mjvar.apps.preflight import _compose, check_hydra_config
    d = _config_dir(tmp_path, {"task/evil.yaml": "# @package _global_\nhydra:\n  callbacks:\n    x:\n"
                                                 "      _target_: builtins.open\n"})
    with hydra_private.initialize_with_config_dir(str(REPO / "conf"), str(d), "train"):
        pristine, cfg = _compose([]), _compose(["task=evil"])
    with pytest.raises(ValueError, match="hydra.callbacks is not mjvar's own"):
        check_hydra_config(cfg, pristine, [])
    check_hydra_config(pristine, pristine, [])


# ---- 2. nothing is written outside the run directory -------------------------------------------------

def test_a_lock_that_is_a_link_out_of_the_run_is_refused_and_the_target_left_alone(capsys, run_copy, tmp_path):
    from mjvar.store.fileio import RunDirError, RunDirLock
    outside = tmp_path / "precious.txt"
    outside.write_text("keep me\n")
    lock = run_copy / ".mjvar.lock"
    if lock.exists():
        lock.unlink()
    lock.symlink_to(outside)
    before = snapshot(run_copy)
    refused(capsys, [f"resume={run_copy}"], ".mjvar.lock is a symbolic link")
    with pytest.raises(RunDirError, match="symbolic link"):   # the job's own lock, were the link made later
        RunDirLock(run_copy)
    assert outside.read_text() == "keep me\n" and snapshot(run_copy) == before


@pytest.mark.parametrize("name", ["progress.jsonl", "progress.csv", "checkpoint.pt", "tb", "train.log"])
def test_any_entry_mjvar_writes_that_is_a_link_is_refused(capsys, run_copy, tmp_path, name):
    target = tmp_path / f"elsewhere_{name}"
    src = run_copy / name
    shutil.move(str(src), str(target)) if src.exists() else target.write_text("")
    src.symlink_to(target)
    refused(capsys, [f"resume={run_copy}"], f"{name} is a symbolic link")


def test_appends_and_the_run_log_never_follow_a_link(tmp_path):
    from mjvar.store.fileio import RunDirError, append_text
    from mjvar.store.runlog import RunLog
    outside = tmp_path / "outside.txt"
    outside.write_text("x")
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "progress.jsonl").symlink_to(outside)
    with pytest.raises(RunDirError):
        append_text(tmp_path / "run" / "progress.jsonl", "row\n")
    with pytest.raises(RunDirError):
        RunLog(tmp_path / "run", {}, tensorboard=False, resume_generation=None)
    assert outside.read_text() == "x"


# ---- 3. no data lost ----------------------------------------------------------------------------------

# the forged checkpoints (valid digests) are scripts/hostile_inputs.py's, which counts them too
sys.path.insert(0, str(REPO / "scripts"))
from hostile_inputs import FORGED_CHECKPOINTS as FORGED, _forged_checkpoint as _forge  # noqa: E402


@pytest.mark.parametrize("case", list(FORGED))
def test_a_forged_checkpoint_with_a_valid_digest_is_refused_before_anything_is_rewritten(capsys, run_copy, case):
    _forge(run_copy, FORGED[case])
    before = snapshot(run_copy)
    refused(capsys, [f"resume={run_copy}"], "checkpoint.pt")
    refused(capsys, [f"hydra.run.dir={run_copy}", "log.checkpoint_every=1", *TINY], "checkpoint.pt")
    assert snapshot(run_copy) == before


@pytest.mark.parametrize("case", ["generation=-5", "best_posteval=x", "steps=1e300", "pending_eps=[1,2,3]"])
def test_the_trainer_itself_validates_the_whole_checkpoint_before_the_run_log(run_copy, case):
    """Past the preflight (a file changed in between), the job refuses it with the run log intact."""
    from mjvar.apps.train import Trainer
    from mjvar.config import TrainConfig
    cfg = TrainConfig.from_dict(ckpt.load_checkpoint(run_copy / "checkpoint.pt")["config"])
    _forge(run_copy, FORGED[case])
    before = snapshot(run_copy)
    with pytest.raises(ckpt.CheckpointError, match="checkpoint.pt"):
        Trainer(cfg, run_copy)
    after = snapshot(run_copy)
    after.pop(".mjvar.lock", None)
    before.pop(".mjvar.lock", None)
    assert after == before


def test_the_torch_generator_state_size_is_torchs():
    import torch
    assert torch.Generator().get_state().numel() == ckpt.TORCH_RNG_BYTES


@pytest.mark.parametrize("change,fragment", [
    (lambda r: ((r / "checkpoint.pt").unlink(), (r / "checkpoint.pt").mkdir()), "checkpoint.pt is a folder"),
    (lambda r: (shutil.rmtree(r / "tb"), (r / "tb").write_text("x")), "tb is not a folder"),
    (lambda r: (r / ".mjvar.lock").unlink(missing_ok=True) or (r / ".mjvar.lock").mkdir(), ".mjvar.lock is a folder"),
])
def test_a_run_directory_mjvar_cannot_use_is_refused_before_compute(capsys, run_copy, change, fragment):
    change(run_copy)
    before = snapshot(run_copy)
    refused(capsys, [f"hydra.run.dir={run_copy}", "log.checkpoint_every=1", *TINY], fragment)
    if (run_copy / "checkpoint.pt").is_file():
        refused(capsys, [f"resume={run_copy}"], fragment)
    assert snapshot(run_copy) == before


def test_a_fresh_run_into_a_directory_whose_checkpoint_is_a_folder_is_refused(tmp_path):
    run = tmp_path / "run"
    (run / "checkpoint.pt").mkdir(parents=True)
    (run / "best.npz").write_bytes(b"keep")
    rc, lines, _ = run_cli("mjvar.train", f"hydra.run.dir={run}", *TINY, cwd=tmp_path)
    assert_one_line(rc, lines, "checkpoint.pt is a folder", prog="mjvar.train")
    assert (run / "best.npz").read_bytes() == b"keep" and sorted(p.name for p in run.iterdir()) == ["best.npz",
                                                                                                    "checkpoint.pt"]


def _row(run, i, text):
    lines = (run / "progress.jsonl").read_text().splitlines()
    lines[i] = text
    (run / "progress.jsonl").write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("change,fragment", [
    (lambda r: (r / "run.json").write_text("[" * 200_000 + "]" * 200_000), "nests deeper than"),
    (lambda r: (r / "progress.jsonl").write_text(
        (r / "progress.jsonl").read_text().replace('"generation": 3,', '"generation": "3",', 1)),
     "generation='3', which is not an integer"),
    (lambda r: _row(r, 1, "[1, 2]"), "line 2 is a JSON list"),
    (lambda r: _row(r, 1, '{"generation": 2, "steps": {"a": 1}}'), "steps={'a': 1}, which is not a number"),
    (lambda r: (r / "progress.jsonl").write_text(
        (r / "progress.jsonl").read_text().replace('"iv": ', '"iv": "high", "x": ', 1)), "iv='high'"),
])
def test_resume_refuses_run_files_it_cannot_use_before_hydra_starts(capsys, unfinished, tmp_path, change, fragment):
    run_copy = tmp_path / "run"
    shutil.copytree(unfinished, run_copy)
    change(run_copy)
    before = snapshot(run_copy)
    refused(capsys, [f"resume={run_copy}"], fragment)
    assert snapshot(run_copy) == before


# ---- 4. tracebacks and late refusals ----------------------------------------------------------------

def test_paths_no_file_system_takes_are_refused(capsys, tmp_path):
    refused(capsys, [f"hydra.run.dir={tmp_path / ('x' * 300)}", *TINY], "has 300 bytes", "at most 255")
    deep = tmp_path / "/".join(["y" * 200] * 21)
    refused(capsys, [f"hydra.run.dir={deep}", *TINY], "allowed: under 4096")
    refused(capsys, [f"resume={tmp_path / ('z' * 300)}"], "at most 255")


@pytest.mark.parametrize("arg", ["resume=", "resume=''", "resume=' '"])
def test_an_empty_resume_is_refused_not_a_fresh_run(capsys, arg):
    refused(capsys, [arg], "resume= takes the run directory to continue")


@pytest.mark.parametrize("others", [["es.sigma=-1"], ["task=ant"], ["es.seed=3", "parallel.workers=2"]])
def test_resume_with_other_keys_is_refused_not_ignored(capsys, run_copy, others):
    refused(capsys, [f"resume={run_copy}", *others], "takes no other keys", others[0])


def test_an_enormous_list_is_refused_at_once(capsys):
    t0 = time.process_time()
    refused(capsys, ["es.sigma=[" + ",".join(["1"] * 20000) + "]"], "has 40010 characters", "at most 8192")
    refused(capsys, ["es.sigma=[" + ",".join(["1"] * 1500) + "]"], "lists 1500 values", "at most 1000")
    assert time.process_time() - t0 < 5


@pytest.mark.parametrize("arg,fragment", [
    ("es.max_steps=9223372036854775808", "<= 9223372036854775807"),
    ("es.seed=99999999999999999999", "<= 9223372036854775807"),
])
def test_integers_beyond_int64_are_refused(capsys, arg, fragment):
    refused(capsys, [arg, *[a for a in TINY if not a.startswith(arg.split("=")[0])]], fragment)


def test_a_budget_beyond_int64_is_refused():
    from mjvar.config import ESConf
    with pytest.raises(ValueError, match="es.max_steps x es.episodes"):
        ESConf(pop_size=4, sigma=0.02, lr=0.01, weight_decay=0.0, max_steps=2 ** 62, episodes=3, postevals=1,
               posteval_seeds="fixed", seed=0)


def test_a_glob_sweep_of_a_group_expands_to_its_options(tmp_path):
    jobs = train_jobs(["task=glob(h*)", f"hydra.sweep.dir={tmp_path}", "es.pop_size=4", "es.max_steps=2000"],
                      multirun=True)
    assert sorted(j.config.task.name for j in jobs) == ["halfcheetah", "hopper", "humanoid"]


def test_a_bogus_mujoco_gl_is_refused_in_one_line(tmp_path):
    from mjvar.apps.preflight import MUJOCO_GL_VALUES
    import dm_control._render.constants as gl
    assert set(MUJOCO_GL_VALUES) == set(gl.OSMESA + gl.GLFW + gl.EGL + gl.NO_RENDERER)
    for extra in ([], ["log.video_every=1"]):   # a subprocess: mujoco's own import fails on it
        proc = subprocess.run([sys.executable, "-m", "mjvar.train", "hydra.run.dir=never", *extra, *TINY],
                              cwd=tmp_path, env=dict(os.environ, MUJOCO_GL="bogus"), capture_output=True, text=True)
        lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
        assert_one_line(proc.returncode, lines, "MUJOCO_GL='bogus' is not allowed", prog="mjvar.train")
        assert list(tmp_path.iterdir()) == []


def test_resume_leaves_nothing_in_the_current_folder(trained, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(trained, run)
    hydra_before = snapshot(run / ".hydra")
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    rc, lines, out = run_cli("mjvar.train", f"resume={run}", cwd=cwd)
    assert rc == 0, "\n".join(lines)
    assert f"run directory {run}" in out
    assert list(cwd.iterdir()) == [] and snapshot(run / ".hydra") == hydra_before


def test_one_json_reader_refuses_deep_nesting_everywhere(tmp_path, run_copy, capsys):
    import safetensors.numpy
    from mjvar.store.fileio import loads_json
    deep = "[" * 100_000 + "]" * 100_000
    with pytest.raises(ValueError, match="nests deeper than 32 levels"):
        loads_json(deep, "x")
    with pytest.raises(ValueError, match="nests deeper than 32 levels"):
        loads_json("[" * 40 + "]" * 40, "x")
    assert loads_json('{"a": [1, {"b": 2}]}', "x") == {"a": [1, {"b": 2}]}
    # a controller file and a checkpoint whose metadata nests 100 000 deep
    f = tmp_path / "deep.npz"
    f.write_bytes(safetensors.numpy.save({"params": np.zeros(3)}, metadata={ckpt.META_KEY: deep}))
    with pytest.raises(ValueError, match="nests deeper") as e:
        ckpt.load_controller(f)
    assert "\n" not in str(e.value)
    (run_copy / "checkpoint.pt").write_bytes(f.read_bytes())
    with pytest.raises(ckpt.CheckpointError, match="nests deeper"):
        ckpt.load_checkpoint(run_copy / "checkpoint.pt")
    assert ckpt.main(["convert", str(f)]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and "nests deeper" in err[0]
    # render run= and evaluate read run.json through check_belongs_to_run
    (run_copy / "run.json").write_text(deep)
    with pytest.raises(ValueError, match="nests deeper"):
        ckpt.check_belongs_to_run(ckpt.load_controller(run_copy / "best.npz"), run_copy / "best.npz", run_copy)


def test_evaluate_refuses_before_any_episode(capsys, trained):
    from mjvar.apps.evaluate import main
    for args, fragment in [(["init_noise=4"], "init_noise=4 is not allowed"),
                           (["episodes=1000000000000"], "episodes=1000000000000 is not allowed"),
                           (["+episodes=3"], "'+episodes=3': episodes already exists")]:
        capsys.readouterr()
        assert main([f"run={trained}", "workers=1", *args]) == 2
        err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
        assert len(err) == 1 and fragment in err[0], err


def test_evaluate_never_writes_through_a_link_out_of_the_run(capsys, run_copy, tmp_path):
    from mjvar.apps.evaluate import main
    shutil.move(str(run_copy / "tb"), str(tmp_path / "elsewhere"))
    (run_copy / "tb").symlink_to(tmp_path / "elsewhere")
    before = snapshot(tmp_path / "elsewhere")
    assert main([f"run={run_copy}", "workers=1"]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and "tb is a symbolic link" in err[0], err
    assert snapshot(tmp_path / "elsewhere") == before and not (run_copy / "evaluation.json").exists()


def test_render_never_writes_through_a_link_out_of_the_run(capsys, run_copy, tmp_path):
    from mjvar.apps.render import main
    shutil.move(str(run_copy / "tb"), str(tmp_path / "elsewhere"))
    (run_copy / "tb").symlink_to(tmp_path / "elsewhere")
    before = snapshot(tmp_path / "elsewhere")
    assert main([f"run={run_copy}", "tensorboard=true", "steps=2", "width=32", "height=32"]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and "tb is a symbolic link" in err[0], err
    assert snapshot(tmp_path / "elsewhere") == before


def test_bench_refuses_an_empty_task_list(capsys):
    from mjvar.apps.bench import main
    assert main(["task=[]"]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and "task=[] names no robot" in err[0]


@pytest.mark.parametrize("change,fragment", [
    (lambda r: (r / "progress.jsonl").write_text(
        (r / "progress.jsonl").read_text().replace('"iv": ', '"iv": "high", "x": ', 1)), "not a row mjvar.train"),
    (lambda r: (r / "progress.jsonl").write_text("[1, 2]\n"), "not a row mjvar.train"),
    (lambda r: (r / "run.json").write_text("[" * 100_000 + "]" * 100_000), "nests deeper"),
])
def test_report_leaves_out_a_run_it_cannot_read_with_a_warning(run_copy, change, fragment):
    from mjvar.analysis.sweep import load_runs
    from mjvar.evaluation.protocol import EvalSettings
    change(run_copy)
    warnings = []
    load_runs([run_copy], evaluate=False, settings=EvalSettings(), warnings=warnings)
    assert any(fragment in w for w in warnings), warnings


@pytest.mark.parametrize("case", ["garbage row", "no run column", "an over-long field"])
def test_reproduction_collect_refuses_before_writing_anything(trained, tmp_path, case):
    from mjvar.analysis.results import ResultsError, collect
    sweep, out = tmp_path / "sweep", tmp_path / "out"
    shutil.copytree(trained, sweep / "run0")
    out.mkdir()
    if case == "garbage row":
        with open(sweep / "run0" / "progress.jsonl", "a") as f:
            f.write('{"generation": "x"}\n')
    elif case == "no run column":
        (out / "runs.csv").write_text("name,task\nr,hopper\n")
    else:
        (out / "runs.csv").write_text("run,task\nr," + "x" * 200_000 + "\n")
    before = snapshot(out)
    with pytest.raises(ResultsError) as e:
        collect(sweep, out)
    assert "\n" not in str(e.value)
    assert snapshot(out) == before


def test_a_full_disk_names_the_file(tmp_path, capsys):
    from mjvar.apps.cli import run_guarded
    from mjvar.store.fileio import atomic_write

    def full(f):
        raise OSError(errno.ENOSPC, "No space left on device")
    target = tmp_path / "checkpoint.pt"
    assert run_guarded("mjvar.train", lambda: atomic_write(target, full), prefix="") == 1
    err = capsys.readouterr().err.strip()
    assert err == f"mjvar.train: cannot write {target}: No space left on device; free space and run it again"


# ---- the Python API and the Gymnasium adapter ---------------------------------------------------------

def test_load_refuses_a_string_for_flat_observation():
    from mjvar.tasks import load
    with pytest.raises(ValueError, match="flat_observation='no' is not allowed"):
        load("hopper", flat_observation="no")


def test_a_controller_refuses_a_nan_observation(trained):
    c = ckpt.load_controller(trained / "best.npz")
    obs = np.zeros(c.policy.obs_size)
    assert np.all(np.isfinite(c.act(obs)))
    with pytest.raises(ValueError, match="NaN or inf"):
        c.act(np.where(np.arange(obs.size) == 2, np.nan, obs))
    with pytest.raises(ValueError, match="real numbers"):
        c.act(obs + 1j)


def test_gymnasium_refuses_a_complex_action():
    gymnasium = pytest.importorskip("gymnasium")
    import warnings
    import mjvar.gym  # noqa: F401
    env = gymnasium.make("mjvar/Hopper-v0")
    env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match="real numbers"):
            env.unwrapped.step(np.zeros(3) + 1j)
    env.close()
    twin = pickle.loads(pickle.dumps(env))   # closed without rendering: nothing was freed, the copy runs
    twin.reset(seed=1)


CLOSED = """
import pickle, sys, gymnasium, mjvar.gym
from mjvar.render.camera import RenderBackendError
env = gymnasium.make("mjvar/Hopper-v0", render_mode="rgb_array", width=32, height=32)
env.reset(seed=0)
try:
    env.render()
except RenderBackendError:
    sys.exit(77)
env.close()
for what in (lambda: pickle.dumps(env), lambda: env.reset(seed=1)):
    try:
        what()
        sys.exit("accepted")
    except RuntimeError as e:
        assert "was closed" in str(e) and "\\n" not in str(e), e
"""


def test_a_closed_rendered_env_refuses_to_be_copied_or_reset_in_one_line():
    pytest.importorskip("gymnasium")
    proc = subprocess.run([sys.executable, "-c", CLOSED], cwd=REPO, capture_output=True, text=True, timeout=300,
                          env=dict(os.environ, MUJOCO_GL="egl"))
    if proc.returncode == 77:
        pytest.skip("no off-screen rendering here")
    assert proc.returncode == 0, proc.stderr[-2000:]
