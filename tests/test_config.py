"""Configuration errors are caught before any compute, and say what is wrong.

Each bad value is tried at both entry points: `mjvar.config.from_hydra` on a composed
config (in-process) and the `python -m mjvar.train` CLI (a subprocess, which must exit
with status 2 and 'configuration error' and leave no run output behind). The message
must name the key, the bad value and what is allowed.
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

REPO = pathlib.Path(__file__).resolve().parents[1]
CONF = REPO / "conf"
RUN_OUTPUTS = ("progress.jsonl", "progress.csv", "checkpoint.pt", "best.npz", "run.json", "tb")
STARTUP_CPU_S = 12.0   # CPU s a refused start may use (test_cli_exits_2_...: measured 5.6-8.2 here)

# override -> fragments the message must contain: the key, the bad value, what is allowed
CASES = {
    "task.name=foo": ["task", "'foo'", "hopper", "walker2d", "halfcheetah", "ant", "humanoid"],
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
    # Hydra passes these through as strings, and bool("no") is True
    "iv.enabled=no": ["iv.enabled", "'no'", "true or false"],
    "log.tensorboard=off": ["log.tensorboard", "'off'", "true or false"],
    "log.console=maybe": ["log.console", "'maybe'", "true or false"],
    "es.pop_size=10000000": ["es.pop_size=10000000", "GiB", "fits in memory"],
    "es.pop_size=10000000 task.hidden=4 es.max_steps=1000000": ["es.pop_size=10000000", "es.max_steps", "not one generation"],
    "noise.init=100": ["noise.init", "100", "[0, 3.1416]"],
    "log.video_every=-1": ["log.video_every", "-1", "integer >= 0"],
    "log.video_every=2.5": ["log.video_every", "2.5", "integer >= 0"],
}
# through the CLI too (a subprocess each, so not the extra cases above)
CLI_CASES = [o for o in CASES if o not in ("noise.init_dist=foo", "es.max_steps=0")]
# config-group options that do not exist: rejected before Hydra composes, listing the options
GROUP_CASES = {
    "task=foo": ["task/foo", "ant", "halfcheetah", "hopper", "humanoid", "walker2d"],
    "reward=foo": ["reward/foo", "ea", "rl"],
    "task=hopper,foo": ["task/foo", "ant", "halfcheetah", "hopper", "humanoid", "walker2d"],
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
    assert (cfg.task, cfg.reward, cfg.es.pop_size, cfg.hidden, cfg.max_steps) == ("hopper", "ea", 40, 50, 50_000_000)
    assert cfg.noise.schedule == "fixed" and cfg.noise.action_max is None
    assert cfg.posteval_seeds == "fixed"   # the authors' trainer
    tiny = from_hydra(compose_cfg("task=ant", "reward=rl", "es.pop_size=4", "noise.schedule=inc_episode",
                                  "noise.action_max=0.55", "parallel.backend=ray"))
    assert (tiny.task, tiny.reward, tiny.es.pop_size, tiny.noise.action_max, tiny.backend) == \
        ("ant", "rl", 4, 0.55, "ray")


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
    assert_names(stderr, CASES[override])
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


def test_group_choices_are_checked_in_sweeps_too_and_sweep_functions_are_left_to_hydra():
    from mjvar.train import check_group_choices
    check_group_choices(["task=hopper,ant", "reward=rl", "+experiment=posture", "es.seed=range(3)",
                         "task=glob(*)", "hydra/launcher=joblib", "noise=a03"], CONF)
    with pytest.raises(ValueError, match=r"noise='a3': there is no noise/a3.yaml; allowed: a001, a03"):
        check_group_choices(["noise=a001,a3"], CONF)


def test_an_unwritable_output_directory_is_a_configuration_error(tmp_path):
    from mjvar.train import check_output_dirs
    locked = tmp_path / "ro"
    locked.mkdir()
    (tmp_path / "file").write_text("x")
    check_output_dirs([f"hydra.run.dir={tmp_path}/new/deeper", "hydra.sweep.dir=${now:%H}"])
    with pytest.raises(ValueError, match=r"hydra.run.dir=.*file/run: .*file is not a directory you can write"):
        check_output_dirs([f"hydra.run.dir={tmp_path}/file/run"])
    if os.geteuid() != 0:   # root writes everywhere
        locked.chmod(0o500)
        with pytest.raises(ValueError, match="not a directory you can write"):
            check_output_dirs([f"hydra.sweep.dir={locked}/sweep"])


def test_differences_name_the_keys_that_decide_results_and_skip_the_run_settings():
    base = from_hydra(compose_cfg())
    settings = from_hydra(compose_cfg("parallel.workers=2", "parallel.backend=ray", "log.checkpoint_every=3",
                                      "log.console=false", "log.video_every=5"))
    assert base.differences(settings) == []
    other = from_hydra(compose_cfg("es.seed=3", "noise.action=0.3", "log.video_every=5"))
    assert base.differences(other) == ["noise", "seed"]
