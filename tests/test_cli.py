"""The command-line convention the smaller tools share (mjvar.cli.hydra_app): typed keys,
the list forms, -m, --cfg job, --help, one-line errors with status 2, and nothing of
Hydra's written where the command runs."""
import dataclasses
import os
import subprocess
import sys
from typing import List, Optional

import pytest

from mjvar.cli import UsageError, check_overrides, hydra_app, key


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
