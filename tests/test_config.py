"""Configuration errors are caught before any compute, and say what is wrong.

Each bad value is tried at both entry points: in-process, `mjvar.config.from_hydra` on a
composed config (a value of the right type that the schema's sections refuse) or the
preflight's check of the command line's values against the schema's types (a value Hydra's
composition would convert or refuse: `no` for a bool, 2.5 for an integer), and the
`python -m mjvar.train` CLI (a subprocess, which must exit with status 2 and
'configuration error' and leave no run output behind). The message must name the key,
the bad value and what is allowed.
"""
import os
import pathlib
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import pytest
from hydra import compose, initialize_config_dir
from hydra.errors import ConfigCompositionException

from mjvar.config import TrainConfig, from_hydra
from mjvar.tasks import ROBOTS

REPO = pathlib.Path(__file__).resolve().parents[1]
CONF = REPO / "conf"
RUN_OUTPUTS = ("progress.jsonl", "progress.csv", "checkpoint.pt", "best.npz", "run.json", "tb")
STARTUP_CPU_S = 12.0   # CPU s a refused start may use (test_cli_exits_2_...: measured 5.6-8.2 here)

# override -> fragments the message must contain: the key, the bad value, what is allowed
CASES = {
    "task.name=foo": ["task", "'foo'", *ROBOTS],
    "reward.name=foo": ["reward", "'foo'", "ea", "rl"],
    "es.sigma=-0.1": ["es.sigma", "-0.1", "> 0"],
    "es.pop_size=5": ["es.pop_size", "5", "even"],
    "es.episodes=0": ["es.episodes", "0", ">= 1"],
    "noise.action=-0.1": ["noise.action", "-0.1", ">= 0"],
    "noise.schedule=foo": ["noise.schedule", "'foo'", "fixed", "inc_episode", "inc_generation"],
    "noise.schedule=inc_episode": ["noise.action_max", "inc_episode", "missing", ">= 0"],
    "parallel.backend=foo": ["parallel.backend", "'foo'", "local", "ray"],
    "noise.init_dist=foo": ["noise.init_dist", "'foo'", "uniform", "gaussian"],
    "es.max_steps=0": ["es.max_steps", "0", ">= 1"],
    "es.posteval_seeds=foo": ["es.posteval_seeds", "'foo'", "fixed", "fresh"],
    "es.pop_size=10000000": ["es.pop_size=10000000", "GiB", "fits in memory"],
    "es.pop_size=10000000 task.hidden=4 es.max_steps=1000000": ["es.pop_size=10000000", "es.max_steps", "not one generation"],
    "noise.init=100": ["noise.init", "100", "[0, 3.1416]"],
    # the schema types it as text: a number arrives as "3" and is held to the address forms
    "parallel.address=3": ["parallel.address", "'3'", "null, auto or host:port"],
    "log.video_every=-1": ["log.video_every", "-1", "integer >= 0"],
    # the body and surface variations: every factor 1 + a*u must stay > 0
    "noise.mass=-0.1": ["noise.mass", "-0.1", ">= 0"],
    "noise.friction=1.0": ["noise.friction", "1.0", "[0, 1)", "factor", "> 0"],
    "noise.length=0.4 noise.body_dist=gaussian": ["noise.length", "0.4", "gaussian", "[0, 0.3333)"],
    "noise.body_dist=foo": ["noise.body_dist", "'foo'", "uniform", "gaussian"],
    "noise.body_scope=foo": ["noise.body_scope", "'foo'", "part", "global"],
    "noise.scheduled=foo": ["noise.scheduled", "'foo'", "action", "friction", "mass", "strength", "length"],
    "noise.scheduled=mass": ["noise.scheduled", "'mass'", "inc_generation"],
    "noise.schedule=inc_generation noise.action_max=1.5 noise.scheduled=strength":
        ["noise.action_max", "1.5", "strength", "[0, 1)"],
}
# values not of the key's type, as Hydra's grammar reads them: refused by the preflight
# before composing (Hydra passes `no` through as a string, which the schema's bool would
# convert, and bool("no") is True; it would refuse `maybe` and 2.5 in a multi-line error)
TYPE_CASES = {
    "iv.enabled=no": ["iv.enabled", "'no'", "true or false"],
    "log.tensorboard=off": ["log.tensorboard", "'off'", "true or false"],
    "log.console=maybe": ["log.console", "'maybe'", "true or false"],
    "log.video_every=2.5": ["log.video_every", "2.5", "integer >= 0"],
    "es.sigma=abc": ["es.sigma", "'abc'", "a number"],
    "task.hidden=true": ["task.hidden", "True", "integer >= 1"],
}
# through the CLI too (a subprocess each, so not the extra cases above)
BODY_CASES = ("noise.mass=-0.1", "noise.length=0.4 noise.body_dist=gaussian", "noise.body_dist=foo",
              "noise.body_scope=foo", "noise.scheduled=foo", "noise.scheduled=mass",
              "noise.schedule=inc_generation noise.action_max=1.5 noise.scheduled=strength")
CLI_CASES = [o for o in CASES if o not in ("noise.init_dist=foo", "es.max_steps=0") + BODY_CASES] + \
    [o for o in TYPE_CASES if o not in ("es.sigma=abc", "task.hidden=true")]
ALL_CASES = {**CASES, **TYPE_CASES}
# config-group options that do not exist: rejected before Hydra composes, listing the options
GROUP_CASES = {
    "task=foo": ["task/foo", *ROBOTS],
    "reward=foo": ["reward/foo", "ea", "rl"],
    "task=hopper,foo": ["task/foo", *ROBOTS],
    "+experiment=foo": ["experiment/foo", "action_noise", "episodes", "posture"],
}


def compose_cfg(*overrides):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose("config", overrides=list(overrides))


def assert_names(message, fragments):
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} missing from the message {message!r}"


# ---- from_hydra ----------------------------------------------------------------------------

def test_the_default_config_and_a_tiny_one_are_valid():
    cfg = from_hydra(compose_cfg())
    assert isinstance(cfg, TrainConfig)
    assert (cfg.task.name, cfg.reward.name, cfg.es.pop_size, cfg.task.hidden, cfg.es.max_steps) == \
        ("hopper", "ea", 40, 50, 50_000_000)
    assert cfg.noise.schedule == "fixed" and cfg.noise.action_max is None
    assert cfg.es.posteval_seeds == "fixed"   # the authors' trainer
    tiny = from_hydra(compose_cfg("task=ant", "reward=rl", "es.pop_size=4", "noise.schedule=inc_episode",
                                  "noise.action_max=0.55", "parallel.backend=ray"))
    assert (tiny.task.name, tiny.reward.name, tiny.es.pop_size, tiny.noise.action_max, tiny.parallel.backend) == \
        ("ant", "rl", 4, 0.55, "ray")


def test_the_schema_is_conf_config_yaml_every_key_of_every_file_a_field():
    """The schema's dotted keys are exactly the keys the YAML files set (conf/config.yaml and
    every option of its groups, under the group's package), and Hydra composes onto it: the
    composed config is typed, so a value of another type is converted or refused as it is
    composed."""
    from omegaconf import OmegaConf
    from mjvar import config as C
    keys = C.keys()
    seen = set()

    def walk(node, prefix):
        for k, v in node.items():
            if k in ("defaults", "hydra"):
                continue
            seen.add(prefix + k)
            assert prefix + k in keys, f"{prefix + k} is in the YAML but not in the schema"
            if isinstance(v, dict):
                walk(v, prefix + k + ".")
    walk(OmegaConf.to_container(OmegaConf.load(CONF / "config.yaml")), "")
    for group in ("task", "reward", "noise", "scale", "experiment"):
        seen.add(group)
        for f in (CONF / group).glob("*.yaml"):
            package = "" if f.read_text().startswith("# @package _global_") else group + "."
            walk(OmegaConf.to_container(OmegaConf.load(f)) or {}, package)
    for f in (REPO / "examples").glob("*/task/*.yaml"):   # robots of one's own: task.robot (a free-form block)
        seen.update(f"task.{k}" for k in OmegaConf.load(f))
    assert seen - {"experiment"} == set(keys), sorted(set(keys) ^ seen)
    cfg = compose_cfg("noise.init=0")
    assert OmegaConf.get_type(cfg) is TrainConfig and cfg.noise.init == 0.0 and isinstance(cfg.noise.init, float)


@pytest.mark.parametrize("override", list(TYPE_CASES))
def test_the_command_line_values_are_held_to_the_schema_types_naming_key_value_and_what_is_allowed(override):
    from mjvar.apps.preflight import check_values
    with pytest.raises(ValueError) as err:
        check_values(override.split())
    assert_names(str(err.value), TYPE_CASES[override])
    check_values(["iv.enabled=false", "log.video_every=3", "es.sigma=1", "es.sigma=0.02,0.03", "es.seed=range(3)",
                  "noise.action_max=null", "hydra.run.dir=x"])


@pytest.mark.parametrize("override", list(CASES))
def test_from_hydra_rejects_a_bad_value_naming_key_value_and_what_is_allowed(override):
    cfg = compose_cfg(*override.split())
    from_hydra(compose_cfg())   # the imports validation needs, outside the measurement
    t0 = time.process_time()
    with pytest.raises(ValueError) as err:
        from_hydra(cfg)
    assert time.process_time() - t0 < 1.0  # validation only (CPU time): nothing is built or run
    assert_names(str(err.value), CASES[override])


@pytest.mark.parametrize("override", ["task=foo", "reward=foo"])
def test_hydra_rejects_an_unknown_config_group_option_listing_the_options(override):
    with pytest.raises(ConfigCompositionException) as err:
        compose_cfg(override)
    assert_names(str(err.value), GROUP_CASES[override])


# ---- the CLI ---------------------------------------------------------------------------------

def _cli(override, tmp):
    """(returncode, stderr, CPU seconds of the child, its run dir). CPU time, not wall time,
    so the check holds on a loaded machine: it is interpreter start and imports only."""
    run_dir = tmp / override.replace("=", "_").replace(".", "_").replace(" ", "_")
    err_path = tmp / (run_dir.name + ".stderr")
    env = dict(os.environ)
    env.pop("HYDRA_FULL_ERROR", None)
    with open(err_path, "w") as err:
        proc = subprocess.Popen([sys.executable, "-m", "mjvar.train", *override.split(), f"hydra.run.dir={run_dir}"],
                                cwd=tmp, env=env, stdout=subprocess.DEVNULL, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return proc.returncode, err_path.read_text(), usage.ru_utime + usage.ru_stime, run_dir


@pytest.fixture(scope="module")
def cli_results(tmp_path_factory):
    """Every bad override through the CLI, two subprocesses at a time."""
    tmp = tmp_path_factory.mktemp("cli")
    overrides = list(CLI_CASES) + list(GROUP_CASES)
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(lambda o: _cli(o, tmp), overrides))
    return tmp, dict(zip(overrides, results))


def _no_run_output(run_dir):
    if not run_dir.exists():
        return
    found = [p.name for p in run_dir.rglob("*") if p.name in RUN_OUTPUTS]
    assert not found, f"{run_dir} holds run output {found}"


@pytest.mark.parametrize("override", CLI_CASES)
def test_cli_exits_2_with_a_configuration_error_before_any_compute(cli_results, override):
    tmp, results = cli_results
    rc, stderr, cpu_s, run_dir = results[override]
    assert rc == 2, stderr[-2000:]
    assert "configuration error" in stderr
    assert_names(stderr, ALL_CASES[override])
    assert "Traceback" not in stderr
    # starting up is ~4.8 CPU s of imports (torch, mujoco, dm_control, Hydra) plus the
    # preflight's composition of every job; a refused start must stay within that, far
    # below a run's first generation with its evaluation and checkpoint
    assert cpu_s < STARTUP_CPU_S, f"{cpu_s:.1f} CPU s: more than starting up and validating"
    _no_run_output(run_dir)
    assert not (tmp / "outputs").exists()


@pytest.mark.parametrize("override", list(GROUP_CASES))
def test_cli_rejects_an_unknown_config_group_option_before_any_compute(cli_results, override):
    tmp, results = cli_results
    rc, stderr, cpu_s, run_dir = results[override]
    assert rc == 2, stderr[-2000:]
    assert "configuration error" in stderr and "Traceback" not in stderr
    assert_names(stderr, GROUP_CASES[override])
    assert cpu_s < STARTUP_CPU_S
    _no_run_output(run_dir)
    assert not (tmp / "outputs").exists()


def test_train_prints_no_glfw_warning_without_a_display(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "MUJOCO_GL")}
    proc = subprocess.run([sys.executable, "-m", "mjvar.train", "--cfg", "job"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "GLFW" not in proc.stderr and "DISPLAY" not in proc.stderr


def test_a_refused_command_line_ends_before_the_trainers_imports(tmp_path):
    """The preflight runs before mjvar.apps.train is imported: a refused command never loads
    torch (about 2.5 s of the 4.3 s the trainer's imports take), nor the trainer."""
    proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "mjvar.train", "es.pop_size=3"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "configuration error: es.pop_size must be an even integer" in proc.stderr
    imported = {line.rsplit("|", 1)[1].strip() for line in proc.stderr.splitlines() if line.startswith("import time:")}
    assert "mjvar.apps.preflight" in imported          # the check did run, and -X importtime saw it
    heavy = imported & {"torch", "mjvar.es", "mjvar.apps.train"}
    assert not heavy, sorted(heavy)


def test_group_choices_are_checked_in_sweeps_too_and_sweep_functions_are_left_to_hydra():
    from mjvar.apps.preflight import check_override_keys
    check_override_keys(["task=hopper,ant", "reward=rl", "+experiment=posture", "es.seed=range(3)",
                         "task=glob(*)", "hydra/launcher=joblib", "noise=a03"], CONF)
    with pytest.raises(ValueError, match=r"noise='a3': there is no noise/a3.yaml; allowed: a001, a03"):
        check_override_keys(["noise=a001,a3"], CONF)
    with pytest.raises(ValueError, match=r"scale= sets the seeds and budget of an experiment preset"):
        check_override_keys(["scale=small"], CONF)


def test_an_unwritable_output_directory_is_a_configuration_error(tmp_path):
    from mjvar.apps.preflight import train_jobs
    locked = tmp_path / "ro"
    locked.mkdir()
    (tmp_path / "file").write_text("x")
    train_jobs(["es.pop_size=4", f"hydra.run.dir={tmp_path}/new/deeper"], multirun=False)
    assert not (tmp_path / "new").exists()
    with pytest.raises(ValueError, match=r"hydra.run.dir: cannot write .*file/run: .*file is not a directory"):
        train_jobs([f"hydra.run.dir={tmp_path}/file/run"], multirun=False)
    if os.geteuid() != 0:   # root writes everywhere
        locked.chmod(0o500)
        with pytest.raises(ValueError, match="cannot write"):
            train_jobs([f"hydra.sweep.dir={locked}/sweep", "es.seed=0,1"], multirun=True)


def test_differences_name_the_keys_that_decide_results_and_skip_the_run_settings():
    base = from_hydra(compose_cfg())
    settings = from_hydra(compose_cfg("parallel.workers=2", "parallel.backend=ray", "log.checkpoint_every=3",
                                      "log.console=false", "log.video_every=5"))
    assert base.differences(settings) == []
    other = from_hydra(compose_cfg("es.seed=3", "noise.action=0.3", "log.video_every=5"))
    assert base.differences(other) == ["es.seed", "noise.action"]
    # another preset of the same runs (scale) or the task's paper settings the keys came from
    # are not results
    same = from_hydra(compose_cfg("+experiment=posture", "scale=small", "es.max_steps=50000000", "task.pop_size=4",
                                  "es.pop_size=40"))
    assert base.differences(same) == []


# a run of mjvar before the schema (commit f375f64, its flat configuration layout): three of
# its generations, written by that commit's mjvar.apps.train.train(cfg, dir, stop_after=3)
OLD_RUN = REPO / "tests" / "data" / "run_f375f64"
OLD_OVERRIDES = ["task=ant", "es.pop_size=4", "task.hidden=4", "es.max_steps=1200", "log.console=false",
                 "parallel.workers=1", "log.tensorboard=false", "reward.alive=0.5", "noise.action=0.05", "es.seed=2"]


def test_a_run_written_before_the_schema_is_read_through_it_and_resumes_to_a_fresh_runs_bytes(tmp_path):
    import json
    import shutil
    import numpy as np
    from mjvar.store import checkpoint as ckpt
    # the fixture is in mjvar 0.1's container too: converted first (the documented step)
    old, new = tmp_path / "old", tmp_path / "new"
    shutil.copytree(OLD_RUN, old)
    for name in ("checkpoint.pt", "best.npz"):
        ckpt.convert(old / name)
    state = ckpt.load_checkpoint(old / "checkpoint.pt")
    assert isinstance(state["config"]["task"], str) and "iv_enabled" in state["config"]   # the flat layout
    fresh = from_hydra(compose_cfg(*OLD_OVERRIDES))
    assert TrainConfig.from_dict(state["config"]) == fresh
    assert TrainConfig.from_dict(json.loads((OLD_RUN / "run.json").read_text())) == fresh
    controller = ckpt.check_belongs_to_run(ckpt.load_controller(old / "best.npz"), old / "best.npz", old)
    assert (controller.noise, controller.reward_alive) == (fresh.noise, 0.5)
    # read through the schema: a bad value in the old layout is refused, naming its key
    bad = {**state["config"], "es": {**state["config"]["es"], "sigma": -1.0}}
    with pytest.raises(ValueError, match="es.sigma"):
        TrainConfig.from_dict(bad)
    bad = {**state["config"], "iv_enabled": "maybe"}
    with pytest.raises(ValueError, match="iv.enabled"):
        TrainConfig.from_dict(bad)
    # resumed by this mjvar, it ends where a fresh run of this mjvar ends, row for row
    env = dict(os.environ, MUJOCO_GL="disable")
    for args in ([f"resume={old}"], [*OLD_OVERRIDES, f"hydra.run.dir={new}"]):
        proc = subprocess.run([sys.executable, "-m", "mjvar.train", *args], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr[-2000:]
    rows = [[{k: v for k, v in json.loads(line).items() if k not in ("wall_s", "steps_per_s")}
             for line in (d / "progress.jsonl").read_text().splitlines()] for d in (old, new)]
    assert rows[0] == rows[1] and len(rows[0]) > 3
    saved = ckpt.load_checkpoint(old / "checkpoint.pt")["config"]
    assert saved["format"] == "mjvar-run-2" and TrainConfig.from_dict(saved) == fresh
    # the noise block is one serialisation: run.json (new), checkpoint, controller file; the old
    # run.json, written before the later noise keys existed, means the same noise (their defaults)
    blocks = [saved["noise"], json.loads((new / "run.json").read_text())["noise"],
              ckpt.load_controller(old / "best.npz").noise.to_dict(), ckpt.load_controller(new / "best.npz").noise.to_dict()]
    assert all(b == fresh.noise.to_dict() for b in blocks), blocks
    from mjvar.variations import NoiseConfig
    assert NoiseConfig.from_dict(json.loads((old / "run.json").read_text())["noise"]) == fresh.noise
