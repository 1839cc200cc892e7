"""The command-line convention the smaller tools share (mjvar.apps.cli.hydra_app): typed keys,
the list forms, -m, --cfg job, --help, one-line errors with status 2, and nothing of
Hydra's written where the command runs."""
import dataclasses
import os
import re
import subprocess
import sys
from typing import List, Optional

import numpy as np
import pytest

from mjvar.settings import UsageError, key
from mjvar.apps.cli import check_overrides, hydra_app


@dataclasses.dataclass
class Toy:
    run: List[str] = key([], "run directories")
    seed: int = key(0, "episode seed")
    noise: Optional[float] = key(None, "noise level")
    tensorboard: bool = key(True, "write TensorBoard")


def jobs(*args, multirun=False):
    return check_overrides(list(args), Toy, multirun).jobs


@pytest.mark.parametrize("args", [["run=[a,b]"], ["run=a,b"], ["run=a", "run=b"], ["+run=a", "run=[b]"],
                                  ["run=['a','b']"]])
def test_every_list_form_is_the_same_list(args):
    assert jobs(*args) == [Toy(run=["a", "b"])]


def test_values_are_typed_by_the_schema():
    [cfg] = jobs("run=/x/y-1.z", "seed=3", "noise=0.25", "tensorboard=no")
    assert cfg == Toy(run=["/x/y-1.z"], seed=3, noise=0.25, tensorboard=False)
    assert jobs("noise=null") == [Toy(noise=None)]


def test_multirun_sweeps_are_one_job_per_combination():
    got = jobs("run=a,b", "seed=1,2", multirun=True)
    assert [(j.run, j.seed) for j in got] == [(["a"], 1), (["a"], 2), (["b"], 1), (["b"], 2)]
    assert [j.seed for j in jobs("seed=range(3)", multirun=True)] == [0, 1, 2]
    assert [j.run for j in jobs("run=[a,b]", multirun=True)] == [["a", "b"]]   # a list is one job


@pytest.mark.parametrize("args,message", [
    (["colour=red"], "unknown key 'colour'; allowed keys: run, seed, noise, tensorboard"),
    (["seed=abc"], "seed='abc' is not allowed: it must be an integer"),
    (["seed=1.5"], "seed=1.5 is not allowed: it must be an integer"),
    (["noise=high"], "noise='high' is not allowed: it must be a number or null"),
    (["tensorboard=maybe"], "tensorboard='maybe' is not allowed: it must be true or false"),
    (["seed=1,2"], "needs -m (multirun)"),
    (["seed=1", "seed=2"], "key 'seed' given twice"),
    (["run=a,b", "run=c"], "key 'run' given twice with a sweep"),
    (["runx"], "argument 'runx' is not key=value"),
    (["~seed"], "is not key=value"),
])
def test_bad_overrides_name_the_key_and_what_is_allowed(args, message):
    multirun = args == ["run=a,b", "run=c"]
    with pytest.raises(UsageError, match=message.replace("(", r"\(").replace(")", r"\)")):
        jobs(*args, multirun=multirun)


def _ran(store):
    def job(cfg):
        store.append(cfg)
        return 0
    return job


def test_the_app_runs_each_job_and_writes_nothing_where_it_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    seen = []
    assert hydra_app("mjvar.toy", Toy, _ran(seen), ["run=a,b", "seed=4"]) == 0
    assert seen == [Toy(run=["a", "b"], seed=4)]
    seen.clear()
    assert hydra_app("mjvar.toy", Toy, _ran(seen), ["-m", "run=a,b"]) == 0
    assert [s.run for s in seen] == [["a"], ["b"]]
    assert os.listdir(tmp_path) == []            # no outputs/, .hydra/, multirun.yaml, log files


def test_checks_run_on_every_job_before_any_starts(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    seen = []

    def check(cfg):
        if cfg.seed == 2:
            raise UsageError("seed=2 is not allowed here")
    assert hydra_app("mjvar.toy", Toy, _ran(seen), ["-m", "seed=1,2"], check=check) == 2
    assert seen == []
    assert capsys.readouterr().err.strip() == "mjvar.toy: error: seed=2 is not allowed here"


def test_cfg_job_prints_the_config_and_runs_nothing(capsys):
    seen = []
    assert hydra_app("mjvar.toy", Toy, _ran(seen), ["run=a,b", "--cfg", "job"],
                     check=lambda cfg: 1 / 0) == 0
    assert seen == []
    assert capsys.readouterr().out.splitlines()[:4] == ["run:", "- a", "- b", "seed: 0"]


def test_help_lists_every_key_with_its_type_and_default(capsys):
    hydra_app("mjvar.toy", Toy, _ran([]), ["--help"], about="the toy tool")
    out = capsys.readouterr().out
    assert out.startswith("the toy tool")
    for name, text in (("run", "a list of strings"), ("seed", "an integer; default 0"),
                       ("noise", "a number or null; default null"), ("tensorboard", "default true")):
        assert name in out and text in out
    assert "--cfg job" in out and "-m, --multirun" in out


@pytest.mark.parametrize("module", ["mjvar.evaluate", "mjvar.report", "mjvar.render", "mjvar.bench",
                                    "mjvar.fidelity"])
def test_every_tool_answers_help_and_cfg_job_without_files(module, tmp_path):
    env = dict(os.environ, MUJOCO_GL="disable", PYTHONPATH=os.pathsep.join(sys.path))
    for args in (["--help"], ["--cfg", "job"]):
        proc = subprocess.run([sys.executable, "-m", module, *args], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr
        assert "seed" in proc.stdout or "task" in proc.stdout
    assert os.listdir(tmp_path) == []


def test_hydras_own_settings_are_refused_in_one_line(tmp_path, monkeypatch, capsys):
    """The tools run their jobs in this process and write nothing of Hydra's: a hydra.*
    key or a launcher would be ignored, so it is refused, naming the keys allowed."""
    monkeypatch.chdir(tmp_path)
    for args in (["hydra.run.dir=out"], ["-m", "hydra/launcher=joblib", "seed=1,2"]):
        assert hydra_app("mjvar.toy", Toy, _ran([]), args) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("mjvar.toy: error: ") and len(err.splitlines()) == 1, err
        assert "Hydra's own settings do not apply" in err and "allowed keys: run, seed, noise, tensorboard" in err
    assert os.listdir(tmp_path) == []


def test_flags_other_than_the_conventions_are_one_line_errors(capsys):
    for args in (["--cfg", "hydra"], ["--shell-completion"]):
        assert hydra_app("mjvar.toy", Toy, _ran([]), args) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "allowed flags: --help, --cfg job, -m" in err, err


def test_a_callers_own_hydra_is_left_as_it_was(tmp_path):
    """The tools compose with Hydra's Compose API; an application that has initialised
    Hydra itself (a test, a notebook) keeps its configuration after calling one."""
    from hydra import compose, initialize_config_dir
    conf = tmp_path / "conf"
    conf.mkdir()
    (conf / "mine.yaml").write_text("colour: red\n")
    seen = []
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        assert hydra_app("mjvar.toy", Toy, _ran(seen), ["seed=5"]) == 0
        assert compose("mine").colour == "red"
    assert seen == [Toy(seed=5)]


@dataclasses.dataclass
class Ruled:
    episodes: int = key(10, "episodes", ge=1)
    level: Optional[float] = key(None, "a level", ge=0, le=1)
    side: int = key(4, "a side", ge=2, le=8, even=True, why="the codec needs it")
    spread: str = key("std", "a spread", choices=("std", "ci95"))


@pytest.mark.parametrize("arg,message", [
    ("episodes=0", "episodes=0 is not allowed: it must be an integer >= 1"),
    ("level=1.5", "level=1.5 is not allowed: it must be a finite number in [0, 1] or null"),
    ("level=nan", "level=nan is not allowed: it must be a finite number in [0, 1] or null"),
    ("side=5", "side=5 is not allowed: it must be an integer in [2, 8], even (the codec needs it)"),
    ("side=10", "side=10 is not allowed"),
    ("spread=iqr", "spread='iqr' is not allowed: it must be one of std, ci95"),
])
def test_a_keys_rule_is_checked_on_the_command_line_and_shown_in_help(arg, message, capsys):
    with pytest.raises(UsageError, match="^" + re.escape(message)):
        check_overrides([arg], Ruled, False)
    hydra_app("mjvar.toy", Ruled, _ran([]), ["--help"])
    rule = message.split("it must be ")[1].split(" (")[0] if "it must be" in message else None
    if rule:
        assert f"({rule}; default" in capsys.readouterr().out


def test_the_same_rule_holds_a_library_value_object():
    from mjvar.evaluation.protocol import EvalSettings, EvaluationError
    from mjvar.render.camera import RenderSettings
    with pytest.raises(EvaluationError, match=r"^episodes=0 is not allowed: it must be an integer in \[1, 1000000\]$"):
        EvalSettings(episodes=0)
    with pytest.raises(UsageError, match=r"^width=95 is not allowed: .*even"):
        RenderSettings(width=95)
    assert RenderSettings(width=np.int64(96)).width == 96     # numpy integers are integers
    with pytest.raises(UsageError, match=r"^seed=True is not allowed"):
        EvalSettings(seed=True)


# -- Hydra's private API (mjvar/apps/hydra_private.py), held to the pinned Hydra -------------------
def test_the_private_hydra_calls_do_what_mjvar_relies_on_in_the_pinned_hydra():
    import hydra
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from omegaconf import OmegaConf

    from mjvar.apps import hydra_private as H
    assert hydra.__version__.startswith(H.TESTED + "."), (
        f"Hydra {hydra.__version__} is installed; mjvar/apps/hydra_private.py is tested on {H.TESTED}.x "
        f"(pyproject pins it): check each call there before moving the pin")
    ns = H.args_parser().parse_args(["-m", "a=1", "b=2,3", "--cfg", "job"])
    assert (ns.multirun, ns.overrides, ns.cfg) == (True, ["a=1", "b=2,3"], "job")
    # the basic sweeper's order: the product, the first key slowest
    assert H.split_sweeps(["a=1,2", "b=x,y", "c=3"]) == [["a=1", "b=x", "c=3"], ["a=1", "b=y", "c=3"],
                                                         ["a=2", "b=x", "c=3"], ["a=2", "b=y", "c=3"]]
    cfg = OmegaConf.create({"a": 1, "b": {"c": 2}})
    H.apply_overrides(OverridesParser.create().parse_overrides(["b.c=5", "+d=3", "~a"]), cfg)
    assert OmegaConf.to_container(cfg) == {"b": {"c": 5}, "d": 3}
    parsed = OverridesParser.create().parse_overrides(["b=2", "a=1", "seed=4"])
    assert H.overrides_dirname(parsed, "=", ",", ["seed"]) == "a=1,b=2"
    # the sweeper preflight recognises is the one hydra-core uses by default
    from hydra.core.config_store import ConfigStore
    from hydra.core.plugins import Plugins  # noqa: F401  (registers the core plugins' configs)
    from hydra.conf import HydraConf
    assert HydraConf().sweeper is not None and H.BASIC_SWEEPER.endswith("BasicSweeper")
    assert ConfigStore.instance().load("hydra/sweeper/basic.yaml").node["_target_"] == H.BASIC_SWEEPER


def test_no_module_but_hydra_private_reaches_into_hydra_internals():
    import pathlib
    package = pathlib.Path(__file__).resolve().parents[1] / "mjvar"
    users = sorted(str(p.relative_to(package)) for p in package.rglob("*.py") if "hydra._internal" in p.read_text())
    assert users == ["apps/hydra_private.py"]
