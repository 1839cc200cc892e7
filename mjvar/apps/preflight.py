"""`python -m mjvar.train`'s command line, checked whole before Hydra starts.

Hydra writes into a job's directory (`.hydra/`, the job's log) before the job's code
runs, and a multirun's launcher starts job 0 before job 1's config is composed. So
everything that can refuse a start is checked here first, for every job, and Hydra is
only started when all of them passed:

1. every override can be read (Hydra's own parser), names a key of mjvar's schema
   (mjvar/config.py) or one of its config groups (with or without `+`/`++`), deletes
   nothing, gives a value of the key's type (each value of a sweep), and chooses an
   option of a group that has a file (`scale=` only with an experiment preset);
2. the config composes (Hydra's Compose API) and, under `-m`, the sweep expands into
   its jobs exactly as Hydra's basic sweeper expands it (its `hydra.sweeper.params`,
   from the experiment presets, and the command line's sweeps);
3. each job's composed config validates (:func:`mjvar.config.from_hydra`) or, for
   `resume=`, the run's checkpoint, its configuration and its run.json agree;
4. each job's run directory: no two jobs share one; a checkpoint already in it is
   intact and of the same configuration (else the run would be refused after Hydra
   rewrote `.hydra/`); no other run is writing it; and it can be created.

Errors are ValueError (a configuration error), CheckpointError or RunDirBusy, each one
line; `mjvar.train` prints it and exits with status 2. The jobs' own checks stay (a
directory can still change between this check and the job's start)."""
from __future__ import annotations

import contextlib
import dataclasses
import json
import pathlib
import sys
from typing import List, Optional, Sequence

from mjvar import config as C
from mjvar.config import TrainConfig, from_hydra
from mjvar.apps import hydra_private
from mjvar.store.fileio import RunDirBusy, RunDirLock
from mjvar.resources import resource

CONFIG_NAME = "config"
JOB_NAME = "train"          # Hydra's job name for python -m mjvar.train


@dataclasses.dataclass
class Job:
    """One job of the command line: its overrides (as the sweeper hands them to the
    launcher), its validated configuration, and the directory it will write."""
    overrides: List[str]
    config: TrainConfig
    run_dir: pathlib.Path
    hydra_dir: pathlib.Path     # where Hydra writes the job's .hydra/ (run_dir but for resume=)
    resume: bool = False


def _one_line(e: BaseException) -> str:
    return " ".join(str(e).split())


# -- 1. the overrides --------------------------------------------------------------------------
def known_keys(conf_dir: Optional[pathlib.Path] = None) -> set:
    """Every key mjvar's config has (dotted; sections included): the schema's."""
    return set(C.keys())


def groups(conf_dir: pathlib.Path) -> List[str]:
    return sorted(p.name for p in conf_dir.iterdir() if p.is_dir())


def _unknown(key: str, keys: set, conf_dir: pathlib.Path) -> ValueError:
    section = key.split(".", 1)[0]
    if section in keys and "." in key:
        near = sorted(k for k in keys if k.startswith(section + ".") and k.count(".") == 1)
        return ValueError(f"unknown key {key!r}; the keys of {section}: {', '.join(near)}")
    tops = sorted(k for k in keys if "." not in k)
    return ValueError(f"unknown key {key!r}; allowed: {', '.join(k + ('' if k == 'resume' else '.*') for k in tops)}"
                      f" and the config groups {', '.join(g + '=' for g in groups(conf_dir))} "
                      "(python -m mjvar.train --help)")


def _values(o) -> Optional[list]:
    """The values an override gives (each of a sweep's list or range), or None where they
    are not known before Hydra expands them (glob, interval) or come from elsewhere (an
    interpolation)."""
    from hydra.core.override_parser.types import ChoiceSweep, RangeSweep
    v = o.value()
    if isinstance(v, ChoiceSweep):
        values = list(v.list)
    elif isinstance(v, RangeSweep):
        values = list(o.sweep_iterator())
    elif o.is_sweep_override():
        return None
    else:
        values = [v]
    return [x for x in values if not (isinstance(x, str) and "${" in x)]


def _check_value(arg: str, key: str, value, k: "C.Key") -> None:
    """A value of the schema's type for `key` (the type and an integer's least value: the
    rest is for the schema's sections to judge), as Hydra's grammar read it: `no` is a
    string, not false; 2.5 not an integer."""
    if value is None:
        return
    kind = k.kind
    ok = (isinstance(value, bool) if kind is bool else
          not isinstance(value, bool) and isinstance(value, int) if kind is int else
          not isinstance(value, bool) and isinstance(value, (int, float)) if kind is float else True)
    if not ok:
        raise ValueError(f"{key}={value!r} is not allowed: it must be {k.allowed}")


def check_values(overrides: Sequence[str]) -> None:
    """ValueError for a value of a job's overrides that is not of its key's type."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    keys = C.keys()
    for o in OverridesParser.create().parse_overrides(list(overrides)):
        k = keys.get(o.key_or_group.lstrip("+"))
        if k is not None and not k.is_section and not o.is_hydra_override():
            for value in _values(o) or []:
                _check_value(o.input_line, o.key_or_group, value, k)


def _check_group_choice(o, conf_dir: pathlib.Path) -> None:
    """An option of mjvar's own config groups (task=, reward=, noise=, +experiment=, also
    as comma-separated sweeps) that has no file: Hydra's own error would exit with status 1."""
    group = o.key_or_group
    choices = sorted(f.stem for f in (conf_dir / group).glob("*.yaml"))
    for value in _values(o) or []:
        if str(value) not in choices:
            raise ValueError(f"{group}={value!r}: there is no {group}/{value}.yaml; allowed: {', '.join(choices)}")


def check_override_keys(args: Sequence[str], conf_dir: pathlib.Path) -> list:
    """The parsed overrides; ValueError for one that cannot be read, names no key of
    mjvar's config (`+`/`++` included: mjvar reads only its own keys), adds a key that
    exists, deletes one, sets a section as a whole, gives a value that is not of the
    key's type, or chooses a group option that does not exist."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException
    parser = OverridesParser.create()
    keys, group_names = C.keys(), set(groups(conf_dir))
    parsed = []
    for arg in args:
        try:
            [o] = parser.parse_overrides([arg])
        except HydraException as e:
            raise ValueError(f"argument {arg!r} cannot be read ({_one_line(e)[:200]}); a value with spaces, "
                             "non-ASCII letters or other special characters must be quoted: key='value'") from None
        parsed.append(o)
        if o.is_hydra_override():
            continue
        key = o.key_or_group
        if key in group_names and "." not in key:   # task=ant, +experiment=posture
            if not o.is_delete():
                _check_group_choice(o, conf_dir)
            continue
        if o.is_delete():
            raise ValueError(f"{arg!r}: keys cannot be removed; give {key}=<value>")
        if key not in keys:
            raise _unknown(key, set(keys), conf_dir)
        if o.is_add():
            raise ValueError(f"{arg!r}: {key} already exists (+ adds a key, and mjvar reads only its own); "
                             f"give {arg.lstrip('+')}")
        if keys[key].is_section:
            near = sorted(k for k in keys if k.startswith(key + ".") and k.count(".") == key.count(".") + 1)
            raise ValueError(f"{arg!r}: {key} is a group of keys, not a value; give one of {', '.join(near)}")
    given = {o.key_or_group.lstrip("+~") for o in parsed}
    if "scale" in given and "experiment" not in given:
        # `scale=` chooses the budget of an experiment preset (Hydra's own error would be a traceback)
        raise ValueError("scale= sets the seeds and budget of an experiment preset; add one: "
                         "+experiment=posture | episodes | action_noise")
    return parsed


# -- 2. composing, and the sweep's jobs ----------------------------------------------------------
def _compose(overrides: Sequence[str]):
    from hydra import compose
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException
    try:
        return compose(CONFIG_NAME, overrides=list(overrides), return_hydra_config=True)
    except (HydraException, OmegaConfBaseException) as e:
        raise ValueError(_one_line(e)) from None


def sweep_jobs(master, parsed) -> List[List[str]]:
    """The jobs' overrides, as Hydra's basic sweeper makes them: the config's
    `hydra.sweeper.params` first, then the command line's (non-Hydra) overrides, each
    sweep expanded and all combined (`BasicSweeper.split_arguments`)."""
    from omegaconf import OmegaConf
    params = master.hydra.sweeper.get("params")
    params = {} if params is None else OmegaConf.to_container(params, resolve=False)
    lines = [f"{k}={v}" for k, v in params.items()] + [o.input_line for o in parsed if not o.is_hydra_override()]
    try:
        jobs = hydra_private.split_sweeps(lines)
    except Exception as e:   # a sweep type the basic sweeper does not take, e.g. interval()
        raise ValueError(_one_line(e)) from None
    return jobs


class _JobComposer:
    """Each job's config as Hydra's launcher composes it (`load_sweep_config`: the
    command line's Hydra overrides, then the job's), at the cost of one composition per
    distinct choice of config groups: Hydra composes the defaults list from the group
    overrides alone and then applies the other overrides, in order, to the result, so the
    composition of a job's group choices is shared by every job that makes them (a
    360-job experiment has 36), and the value overrides are applied to a copy of it the
    way Hydra applies them. A job whose overrides do not fit that split is composed whole."""

    def __init__(self, hydra_args: Sequence[str], group_names: set):
        from hydra.core.override_parser.overrides_parser import OverridesParser
        self.parser = OverridesParser.create()
        self.hydra_args, self.group_names, self.cache = list(hydra_args), group_names, {}

    def _is_group(self, o) -> bool:
        key = o.key_or_group
        return "/" in key or (key in self.group_names and "." not in key)

    def compose(self, overrides: List[str]):
        import copy
        from omegaconf import open_dict
        lines = self.hydra_args + overrides
        parsed = self.parser.parse_overrides(lines)
        key = tuple(o.input_line for o in parsed if self._is_group(o))
        if key not in self.cache:
            self.cache[key] = _compose(list(key))
        cfg = copy.deepcopy(self.cache[key])
        try:
            hydra_private.apply_overrides([o for o in parsed if not self._is_group(o)], cfg)
        except Exception:
            return _compose(lines)
        app = [o for o in parsed if not o.is_hydra_override()]
        with open_dict(cfg.hydra):
            cfg.hydra.overrides.hydra = [o.input_line for o in parsed if o.is_hydra_override()]
            cfg.hydra.overrides.task = [o.input_line for o in app]
            od = cfg.hydra.job.config.override_dirname
            cfg.hydra.job.override_dirname = hydra_private.overrides_dirname(app, od.kv_sep, od.item_sep,
                                                                             od.exclude_keys)
        return cfg


# -- 3. the run directory ------------------------------------------------------------------------
def _app_container(cfg) -> dict:
    """The composed config without its `hydra` node, resolved: what the job's function
    gets, as plain dicts (without copying the large `hydra` node)."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException
    try:
        return {k: OmegaConf.to_container(cfg[k], resolve=True) if OmegaConf.is_config(cfg[k]) else cfg[k]
                for k in cfg if k != "hydra"}
    except OmegaConfBaseException as e:
        raise ValueError(_one_line(e)) from None


def _run_dir(cfg, multirun: bool, num: int) -> pathlib.Path:
    """The job's directory, resolved as Hydra's launcher resolves it (job number set, the
    `hydra:` resolver answering from this job's config)."""
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf, open_dict
    from omegaconf.errors import OmegaConfBaseException
    with open_dict(cfg):
        cfg.hydra.job.num = num
        cfg.hydra.job.id = f"{cfg.hydra.job.name}_{num}"
    # what HydraConfig.set_config does, less its masked copy of the whole config (the
    # `hydra:` resolver reads only `.cfg.hydra`)
    HydraConfig.instance().cfg = cfg
    try:
        if multirun:
            return pathlib.Path(str(OmegaConf.select(cfg, "hydra.sweep.dir"))) / str(
                OmegaConf.select(cfg, "hydra.sweep.subdir"))
        return pathlib.Path(str(OmegaConf.select(cfg, "hydra.run.dir")))
    except OmegaConfBaseException as e:
        raise ValueError(f"the job's directory cannot be resolved: {_one_line(e)}") from None


def _saved_config(path: pathlib.Path, state) -> TrainConfig:
    from mjvar.store.checkpoint import CheckpointError
    try:
        return TrainConfig.from_dict(state["config"])
    except (KeyError, TypeError, ValueError, AttributeError) as e:
        raise CheckpointError(f"{path} holds a configuration mjvar cannot use ({_one_line(e)}); start a fresh "
                              "run in another directory, or resume from an intact copy") from None


def check_existing_run(cfg: TrainConfig, run_dir: pathlib.Path) -> None:
    """A fresh run into `run_dir`: a checkpoint already there must be intact and of the
    same configuration (then the run continues it, as a re-run sweep does)."""
    from mjvar.store import checkpoint as ckpt
    if not run_dir.is_dir():
        return
    RunDirLock.check_free(run_dir)
    path = run_dir / "checkpoint.pt"
    state = ckpt.load_checkpoint(path)
    if state is None:
        return
    changed = _saved_config(path, state).differences(cfg)
    if changed:
        raise ckpt.CheckpointError(f"{path} was written with another configuration ({', '.join(changed)} differ); "
                                   "resume it with its own (python -m mjvar.train resume=DIR), or give this run "
                                   "another directory")


def _lookup(tree, key: str):
    """(the dotted key, its value) of `key` in the nested `tree`, or of the part of it that
    holds a value where `key` needs a section; (None, None) where the file has no such key."""
    node, path = tree, []
    for part in key.split("."):
        if not isinstance(node, dict):
            return ".".join(path), node
        if part not in node:
            return None, None
        node = node[part]
        path.append(part)
    return key, node


def check_resume(run_dir: pathlib.Path) -> TrainConfig:
    """The configuration `resume=run_dir` continues with, once the run's checkpoint is
    intact and valid and its run.json (when there is one) says the same."""
    from mjvar.store import checkpoint as ckpt
    if not run_dir.is_dir():
        raise ValueError(f"resume={run_dir}: there is no such directory (resume= takes a run directory "
                         "holding a checkpoint.pt)")
    path = run_dir / "checkpoint.pt"
    state = ckpt.load_checkpoint(path)
    if state is None:
        raise ValueError(f"resume={run_dir}: no checkpoint.pt in that directory")
    cfg = _saved_config(path, state)
    RunDirLock.check_free(run_dir)
    run_json = run_dir / "run.json"
    if run_json.is_file():
        try:
            saved = json.loads(run_json.read_text())
        except (ValueError, UnicodeDecodeError) as e:
            raise ckpt.CheckpointError(f"{run_json} is not JSON ({_one_line(e)}); it must be the run's "
                                       "configuration as mjvar.train wrote it") from None
        if not isinstance(saved, dict):
            raise ckpt.CheckpointError(f"{run_json} is not a JSON object (it holds a {type(saved).__name__}); "
                                       "it must be the run's configuration as mjvar.train wrote it")
        try:
            saved = C.upgrade(saved)
        except ValueError as e:
            raise ckpt.CheckpointError(f"{run_json}: {e}") from None
        for key, value in C.compared(cfg.to_dict()).items():
            found, said = _lookup(saved, key)
            if found is None or (found == key and said == value):
                continue
            raise ckpt.CheckpointError(
                f"{run_json} says {found}={said!r} and {path} says {key}={value!r}: the two files are "
                "not of one run; restore the run's run.json, or start a fresh run in another directory")
    return cfg


def check_can_create(path: pathlib.Path, key: str) -> None:
    """ValueError unless the directory `path` exists or can be made (probed by making and
    removing a directory beside where it would go: permissions alone do not say it, e.g.
    for root under /proc)."""
    from mjvar.settings import UsageError
    from mjvar.apps.cli import check_writable_dir
    try:
        check_writable_dir(path, key)
    except UsageError as e:
        raise ValueError(str(e)) from None


# -- all of it -------------------------------------------------------------------------------------
def train_jobs(args: Sequence[str], multirun: bool, validate: bool = True) -> List[Job]:
    """Every job of `python -m mjvar.train [-m] <args>` checked as above (`validate=False`:
    only steps 1 and 2, for --cfg). The first problem raises (see the module's doc)."""
    from hydra import initialize_config_dir
    conf_dir = pathlib.Path(resource("conf"))
    parsed = check_override_keys(args, conf_dir)
    hydra_args = [o.input_line for o in parsed if o.is_hydra_override()]
    jobs: List[Job] = []
    with initialize_config_dir(config_dir=str(conf_dir), version_base="1.3", job_name=JOB_NAME):
        if multirun:
            master = _compose([o.input_line for o in parsed if not o.is_sweep_override()])
            if master.hydra.sweeper.get("_target_") != hydra_private.BASIC_SWEEPER:
                return []        # another sweeper expands its own jobs; each job checks itself
            job_args = sweep_jobs(master, parsed)
            if validate:
                check_can_create(pathlib.Path(str(master.hydra.sweep.dir)), "hydra.sweep.dir")
        else:
            job_args = [[o.input_line for o in parsed if not o.is_hydra_override()]]
        composer = _JobComposer(hydra_args, set(groups(conf_dir)))
        for num, overrides in enumerate(job_args):
            where = f" (job {num} of the sweep: {' '.join(overrides)})" if multirun else ""
            try:
                check_values(overrides)
            except ValueError as e:
                raise ValueError(f"{e}{where}") from None
            cfg = composer.compose(list(overrides)) if multirun else _compose(hydra_args + list(overrides))
            if not validate:
                continue
            try:
                app = _app_container(cfg)
                run_dir = _run_dir(cfg, multirun, num)
                if app.get("resume"):
                    resumed = pathlib.Path(str(app["resume"]))
                    jobs.append(Job(list(overrides), check_resume(resumed), resumed, run_dir, resume=True))
                    continue
                jobs.append(Job(list(overrides), from_hydra(app), run_dir, run_dir))
            except ValueError as e:
                raise type(e)(f"{e}{where}") from None
    if not validate:
        return jobs
    seen = {}
    for num, job in enumerate(jobs):
        other = seen.setdefault(job.run_dir.resolve(), num)
        if other != num:
            raise ValueError(f"jobs {other} and {num} of the sweep would both write {job.run_dir}; give "
                             "hydra.sweep.subdir a part for every swept key (e.g. ${es.seed})")
    for job in jobs:
        if not job.resume:
            check_existing_run(job.config, job.run_dir)
    for job in jobs:
        check_can_create(job.hydra_dir, "hydra.sweep.dir" if multirun else "hydra.run.dir")
    return jobs


def preflight(argv) -> None:
    """The whole command line of `python -m mjvar.train` checked before Hydra starts (every
    override, every job's config, every job's directory): a problem is one line on stderr
    and exit status 2, with nothing written. Light on purpose: it imports neither torch nor
    the trainer, so a refused command ends in about a second."""
    ns = hydra_private.args_parser().parse_args(argv)
    if ns.help or ns.hydra_help or ns.info or ns.shell_completion or ns.config_name or ns.config_path \
            or ns.config_dir:
        return   # Hydra's own screens, or another config than mjvar's
    with refused_in_one_line():
        train_jobs(ns.overrides, ns.multirun, validate=not ns.cfg)


@contextlib.contextmanager
def refused_in_one_line():
    """A bad configuration, checkpoint or busy run directory ends the command in one line
    with exit status 2 (before Hydra starts, and again in the job)."""
    from mjvar.store.checkpoint import CheckpointError
    try:
        yield
    except (CheckpointError, RunDirBusy) as e:
        print(f"mjvar.train: {e}", file=sys.stderr)
        sys.exit(2)
    except ValueError as e:
        print(f"mjvar.train: configuration error: {e}", file=sys.stderr)
        sys.exit(2)
