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
import os
import pathlib
import re
import sys
from typing import List, Mapping, Optional, Sequence

from mjvar import config as C
from mjvar.config import TrainConfig, from_hydra
from mjvar.apps import hydra_private
from mjvar.store.fileio import RunDirError, RunDirLock, read_json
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


def _check_group_choice(o, conf_dir: pathlib.Path, extra_dir: Optional[pathlib.Path] = None) -> None:
    """An option of mjvar's own config groups (task=, reward=, noise=, +experiment=, also
    as comma-separated sweeps) that has no file (in mjvar's conf or the --config-dir):
    Hydra's own error would exit with status 1."""
    group = o.key_or_group
    choices = sorted({f.stem for d in (conf_dir, extra_dir) if d is not None for f in (d / group).glob("*.yaml")})
    for value in _values(o) or []:
        if group == "task" and str(value).startswith("dmc:"):   # a dm_control suite task (mjvar.tasks.dmc)
            from mjvar.tasks import dmc
            dmc.parse(str(value))
            continue
        if str(value) not in choices:
            raise ValueError(f"{group}={value!r}: there is no {group}/{value}.yaml; allowed: {', '.join(choices)}"
                             + (" or dmc:<domain>-<task> (a dm_control suite task)" if group == "task" else ""))


def check_override_keys(args: Sequence[str], conf_dir: pathlib.Path,
                        extra_dir: Optional[pathlib.Path] = None) -> list:
    """The parsed overrides; ValueError for one that is too long to read, cannot be read,
    names no key of mjvar's config (`+`/`++` included: mjvar reads only its own keys),
    adds a key that exists, deletes one, sets a section as a whole, places a group
    elsewhere (`@`), gives a value that is not of the key's type or calls a resolver,
    chooses a group option that does not exist, or is a Hydra setting outside
    :data:`HYDRA_KEYS` (:func:`check_hydra_override`)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException
    parser = OverridesParser.create()
    keys, group_names = C.keys(), set(groups(conf_dir))
    parsed = []
    for arg in args:
        check_argument_size(arg)
        try:
            [o] = parser.parse_overrides([arg])
        except HydraException as e:
            raise ValueError(f"argument {arg!r} cannot be read ({_one_line(e)[:200]}); a value with spaces, "
                             "non-ASCII letters or other special characters must be quoted: key='value'") from None
        parsed.append(o)
        if o.package is not None:
            raise ValueError(f"{arg!r}: a config group cannot be placed elsewhere (@{o.package}); give "
                             f"{o.key_or_group}=<option>")
        if o.is_hydra_override():
            check_hydra_override(o)
            continue
        key = o.key_or_group
        if key in group_names and "." not in key:   # task=ant, +experiment=posture
            if not o.is_delete():
                _check_group_choice(o, conf_dir, extra_dir)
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
        for value in _all_values(o):
            check_interpolation(key, value, keys)
    resume = [o for o in parsed if o.key_or_group == "resume"]
    for o in resume:
        for v in ([] if o.is_sweep_override() else [o.value()]):
            if v is not None and not str(v).strip():
                _resume_path(v, "")
    others = [o.input_line for o in parsed if not o.is_hydra_override() and o.key_or_group != "resume"]
    if resume and others:
        raise ValueError(f"resume= continues a run with its own configuration, and takes no other keys (given: "
                         f"{' '.join(others)[:300]}); allowed beside it: hydra.run.dir, or start a fresh run "
                         "without resume=")
    given = {o.key_or_group.lstrip("+~") for o in parsed}
    if "scale" in given and "experiment" not in given:
        # `scale=` chooses the budget of an experiment preset (Hydra's own error would be a traceback)
        raise ValueError("scale= sets the seeds and budget of an experiment preset; add one: "
                         "+experiment=posture | episodes | action_noise")
    return parsed


MAX_ARGUMENT = 8192        # characters of one command-line argument (a path is at most 4096)
MAX_ARGUMENT_ITEMS = 1000  # values of one argument's list or sweep (Hydra's parser takes quadratic time)


def check_argument_size(arg: str) -> None:
    """ValueError for an argument too long to be read in a moment (Hydra's parser needs
    about 80 CPU-seconds for a list of 20 000 values)."""
    if len(arg) > MAX_ARGUMENT:
        raise ValueError(f"argument {arg[:40]!r}... has {len(arg)} characters; allowed: at most {MAX_ARGUMENT}")
    items = arg.count(",") + 1
    if items > MAX_ARGUMENT_ITEMS:
        raise ValueError(f"argument {arg[:40]!r}... lists {items} values; allowed: at most {MAX_ARGUMENT_ITEMS} "
                         "(a sweep over more seeds: es.seed='range(N)')")


def _all_values(o) -> list:
    """Every value an override gives (each of a list or a sweep, nested lists and dicts
    walked), for the checks that hold for any value."""
    from hydra.core.override_parser.types import ChoiceSweep, RangeSweep
    v = o.value()
    out, stack = [], [list(v.list) if isinstance(v, ChoiceSweep) else [] if isinstance(v, RangeSweep) else v]
    while stack:
        x = stack.pop()
        if isinstance(x, dict):
            out.extend(x.keys())
            stack.extend(x.values())
        elif isinstance(x, (list, tuple)):
            stack.extend(x)
        else:
            out.append(x)
    return out


_RESOLVER = re.compile(r"\$\{\s*([^{}:\s]*)\s*:")   # ${name:...}: a resolver's call, nested ones too


def check_interpolation(key: str, value, keys: dict = None, resolvers: Sequence[str] = ()) -> None:
    """ValueError for a value of `key` that calls a resolver (`${name:...}`, nested ones
    included) other than `resolvers` (`${now:%H}` in hydra.run.dir): a resolver is a
    function, and `es.sigma=${now:%S}` would be a number drawn from the clock. A plain
    reference to another key (`${task.max_steps}`, `${hydra.job.num}`) is allowed."""
    if not isinstance(value, str) or "${" not in value:
        return
    for name in _RESOLVER.findall(value):
        if name not in resolvers:
            also = f" and the resolvers {', '.join(r + ':' for r in resolvers)}" if resolvers else ""
            raise ValueError(f"{key}={value!r} is not allowed: a value may refer to another key (${{task.max_steps}})"
                             f"{also}; it may not call the resolver {name}: (a function)")


# Hydra's settings a command line may give (docs/guide/configs-allowed.md): where a run
# writes, and which of the launchers mjvar is tested with runs a sweep. Everything else of
# Hydra's (callbacks, logging configs, the sweeper, _target_ of anything, the search path)
# would let a command line or a config file have Hydra call a function of its choice.
HYDRA_KEYS = ("hydra.run.dir", "hydra.sweep.dir", "hydra.sweep.subdir", "hydra.output_subdir")
HYDRA_RESOLVERS = ("now", "hydra")      # what the folder keys may interpolate (conf/config.yaml does)
LAUNCHERS = hydra_private.LAUNCHERS   # hydra/launcher=<name> -> its class
FACTORY_KEYS = ("_target_", "()", "_args_", "_partial_", "_recursive_", "_convert_")
CONFIG_GROUPS = ("task", "noise", "reward", "experiment", "scale")   # what a --config-dir may add to


def _hydra_allowed() -> str:
    return (f"allowed: {', '.join(HYDRA_KEYS)}, hydra/launcher={'|'.join(LAUNCHERS)} and hydra.launcher.<a key "
            "of that launcher> (docs/guide/configs-allowed.md)")


def check_hydra_override(o) -> None:
    """ValueError for a Hydra override the command line may not give: anything outside
    HYDRA_KEYS, `hydra/launcher=` and `hydra.launcher.<key>` (that key is checked against
    the launcher once composed: :func:`check_hydra_config`), any `+`, `++`, `~` of them,
    a sweep of them, or a value that holds a function's name (`_target_`)."""
    arg, key = o.input_line, o.key_or_group
    if o.is_add() or o.is_force_add() or o.is_delete():
        raise ValueError(f"{arg!r}: Hydra's settings cannot be added or removed from mjvar.train's command line; "
                         + _hydra_allowed())
    if o.is_sweep_override():
        raise ValueError(f"{arg!r}: Hydra's settings take one value, not a sweep; " + _hydra_allowed())
    value = o.value()
    if key == "hydra/launcher":
        if value not in LAUNCHERS:
            raise ValueError(f"hydra/launcher={value!r} is not allowed: it must be one of {', '.join(LAUNCHERS)}")
        return
    if "/" in key:
        raise ValueError(f"{arg!r}: Hydra's config groups cannot be chosen (its logging configs, sweeper and "
                         f"callbacks would call functions a config names); " + _hydra_allowed())
    if key in HYDRA_KEYS:
        if isinstance(value, (dict, list)):
            raise ValueError(f"{arg!r}: {key} is a folder, not a {type(value).__name__}")
        check_interpolation(key, value, C.keys(), HYDRA_RESOLVERS)
        if key == "hydra.output_subdir" and value is not None:
            check_output_subdir(str(value))
        return
    if key.startswith("hydra.launcher.") and key.split(".")[2] not in FACTORY_KEYS:
        for v in _all_values(o):
            if v in FACTORY_KEYS or (isinstance(v, str) and "${" in v):
                raise ValueError(f"{arg!r}: a launcher's setting may not name a function ({v!r}) or interpolate")
        return
    raise ValueError(f"{arg!r}: this Hydra setting cannot be given to mjvar.train (it could have Hydra call a "
                     "function, or write outside the run); " + _hydra_allowed())


def check_output_subdir(value: str) -> None:
    """hydra.output_subdir (where Hydra writes .hydra/): a folder inside the run directory."""
    parts = pathlib.PurePath(value).parts
    if pathlib.PurePath(value).is_absolute() or ".." in parts or not parts:
        raise ValueError(f"hydra.output_subdir={value!r} is not allowed: it must be null or a folder inside the "
                         "run directory (a relative path without ..)")


def check_hydra_config(cfg, pristine, arg_keys: Sequence[str], where: str = "") -> None:
    """A composed config's Hydra part against mjvar's own (`pristine`: conf/config.yaml
    composed without overrides): the callbacks, the logging configs, the sweeper (its
    params aside: the experiment presets' sweeps) and the search path exactly mjvar's, the
    launcher one of LAUNCHERS, each `hydra.launcher.<key>` given a key that launcher has
    and no factory key anywhere in its settings, and .hydra/ inside the run directory.
    ValueError naming the first that is not: whatever set it (a --config-dir file, an
    override), Hydra would call a function mjvar did not choose."""
    from omegaconf import OmegaConf

    def node(c, path):
        v = OmegaConf.select(c, path)
        return OmegaConf.to_container(v, resolve=False) if OmegaConf.is_config(v) else v

    for path in ("hydra.callbacks", "hydra.job_logging", "hydra.hydra_logging", "hydra.searchpath"):
        if node(cfg, path) != node(pristine, path):
            raise ValueError(f"{path} is not mjvar's own{where}: a config may not set Hydra's callbacks, "
                             "logging configs or search path (each could call a function); " + _hydra_allowed())
    sweeper, mine = dict(node(cfg, "hydra.sweeper") or {}), dict(node(pristine, "hydra.sweeper") or {})
    sweeper.pop("params", None)
    mine.pop("params", None)
    if sweeper != mine:
        raise ValueError(f"hydra.sweeper is not mjvar's own (Hydra's basic sweeper){where}; a config may not "
                         "choose another; " + _hydra_allowed())
    launcher = node(cfg, "hydra.launcher") or {}
    if launcher.get("_target_") not in LAUNCHERS.values():
        raise ValueError(f"hydra.launcher._target_={launcher.get('_target_')!r} is not one of mjvar's launchers"
                         f"{where}; allowed: hydra/launcher={'|'.join(LAUNCHERS)}")
    check_launcher_keys(cfg, arg_keys)
    stack = [launcher]
    while stack:
        x = stack.pop()
        if isinstance(x, dict):
            for k, v in x.items():
                if k in FACTORY_KEYS and x is not launcher:
                    raise ValueError(f"hydra.launcher holds {k}{where}: a config may not name a function")
                stack.append(v)
        elif isinstance(x, list):
            stack.extend(x)
    sub = OmegaConf.select(cfg, "hydra.output_subdir")
    if sub is not None:
        check_output_subdir(str(sub))


def check_launcher_keys(cfg, arg_keys: Sequence[str]) -> None:
    """ValueError for a `hydra.launcher.<key>` override whose key the composed launcher
    (`cfg.hydra.launcher`) does not have, or that is one of FACTORY_KEYS."""
    from omegaconf import OmegaConf
    launcher = OmegaConf.to_container(cfg.hydra.launcher, resolve=False)
    for k in arg_keys:
        if k.startswith("hydra.launcher."):
            part = k.split(".")[2]
            if part not in launcher or part in FACTORY_KEYS:
                name = next((n for n, t in LAUNCHERS.items() if t == launcher.get("_target_")), "?")
                have = sorted(x for x in launcher if x not in FACTORY_KEYS)
                raise ValueError(f"{k} is not a setting of hydra/launcher={name}; allowed: "
                                 f"{', '.join('hydra.launcher.' + x for x in have) or 'none (it has no settings)'}")


# -- a --config-dir: only mjvar's groups, only mjvar's keys ---------------------------------------
_OPTION = re.compile(r"[\w.-]+")


def _package_of(text: str) -> Optional[str]:
    """The `# @package X` of a config file's header (its first comment lines), or None."""
    for line in text.splitlines():
        line = line.strip()
        if not line.startswith("#") and line:
            break
        m = re.match(r"#\s*@package\s+(\S+)", line)
        if m:
            return m.group(1)
    return None


def _check_defaults(where: str, group: str, defaults) -> None:
    if not isinstance(defaults, list):
        raise ValueError(f"{where}: defaults must be a list")
    for entry in defaults:
        if isinstance(entry, str):
            if entry == "_self_" or _OPTION.fullmatch(entry):
                continue
            raise ValueError(f"{where}: the defaults entry {entry!r} is not allowed: it must be _self_ or an option "
                             f"of {group}/")
        if not (isinstance(entry, dict) and len(entry) == 1):
            raise ValueError(f"{where}: the defaults entry {entry!r} is not allowed: it must be _self_, an option, "
                             f"or one '<group>: <option>' of {', '.join(CONFIG_GROUPS)}")
        [(name, option)] = entry.items()
        target = str(name).split()[-1].lstrip("/")
        words = str(name).split()[:-1]
        if set(words) - {"override", "optional"} or "@" in target or target not in CONFIG_GROUPS \
                or not (option is None or (isinstance(option, str) and _OPTION.fullmatch(option))):
            raise ValueError(f"{where}: the defaults entry {entry!r} is not allowed: a config dir's files may choose "
                             f"options of mjvar's groups only ({', '.join(CONFIG_GROUPS)}), never Hydra's")


def _is_mapping(kind) -> bool:
    import typing
    return kind is dict or typing.get_origin(kind) in (dict, typing.Dict, Mapping)


def _check_block(where: str, key: str, block, keys: dict) -> None:
    """A key whose value is a block of its own (task.robot): whatever it holds is for its
    section's checks to judge, but no factory key and no resolver anywhere in it."""
    stack = [(key, block)]
    while stack:
        at, node = stack.pop()
        if isinstance(node, dict):
            for k, v in node.items():
                if str(k) in FACTORY_KEYS:
                    raise ValueError(f"{where}: {at}.{k} would have Hydra call a function; a config may not name one")
                stack.append((f"{at}.{k}", v))
        elif isinstance(node, list):
            stack.extend((f"{at}.{i}", v) for i, v in enumerate(node))
        else:
            check_interpolation(at, node, keys)


def _check_tree(where: str, tree, prefix: str, keys: dict, group_names: set) -> None:
    """Every key of a config file's content (placed at `prefix`) a value key of mjvar's
    schema, or one of the Hydra keys a preset may set (the folders, the sweeper's params
    over mjvar's keys); every value a literal or a reference to another key."""
    stack = [(tree, prefix)]
    while stack:
        node, at = stack.pop()
        for k, v in node.items():
            k = str(k)
            if k in FACTORY_KEYS:
                raise ValueError(f"{where}: {at}{k} would have Hydra call a function; a config may not name one")
            key = f"{at}{k}"
            if key == "hydra.sweeper.params":
                if not isinstance(v, dict):
                    raise ValueError(f"{where}: hydra.sweeper.params must map mjvar's keys to their sweeps")
                for swept, sweep in v.items():
                    if not (str(swept) in group_names or (str(swept) in keys and not keys[str(swept)].is_section)):
                        raise ValueError(f"{where}: hydra.sweeper.params sweeps {swept!r}, which is not a key or "
                                         "config group of mjvar's")
                    if isinstance(sweep, (dict, list)) or (isinstance(sweep, str) and "${" in sweep):
                        raise ValueError(f"{where}: hydra.sweeper.params.{swept} must be a sweep such as a,b or "
                                         "range(5)")
                continue
            if key in keys and _is_mapping(keys[key].kind):   # a key whose value is a block (task.robot)
                _check_block(where, key, v, keys)
                continue
            if isinstance(v, dict):
                if key in ("hydra", "hydra.sweep", "hydra.run", "hydra.sweeper") or (key in keys and keys[key].is_section):
                    stack.append((v, key + "."))
                    continue
                raise ValueError(f"{where}: {key} is not a section of mjvar's config; allowed: its keys "
                                 "(python -m mjvar.train --help) and hydra.run.dir, hydra.sweep.dir, "
                                 "hydra.sweep.subdir, hydra.sweeper.params")
            if key in ("hydra.run.dir", "hydra.sweep.dir", "hydra.sweep.subdir"):
                if isinstance(v, list):
                    raise ValueError(f"{where}: {key} is a folder, not a list")
                check_interpolation(key, v, keys, HYDRA_RESOLVERS)
                continue
            if key not in keys or keys[key].is_section:
                raise ValueError(f"{where}: {key} is not a key of mjvar's config; a config dir's files may set "
                                 "mjvar's keys (python -m mjvar.train --help) and hydra.run.dir, hydra.sweep.dir, "
                                 "hydra.sweep.subdir, hydra.sweeper.params, nothing else")
            if isinstance(v, list):
                raise ValueError(f"{where}: {key} takes one value, not a list")
            check_interpolation(key, v, keys)


def check_config_dir(config_dir, conf_dir: pathlib.Path) -> pathlib.Path:
    """The absolute `--config-dir` once it holds nothing but options of mjvar's groups
    (CONFIG_GROUPS: folders of .yaml files) whose content sets mjvar's keys only: no
    other folder (Hydra's own groups: hydra/job_logging, ...), no primary config, no
    nested group, no `_target_`, no resolver, no Hydra setting but the folders and a
    preset's sweep (docs/guide/configs-allowed.md). ValueError naming the file and key."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException
    import yaml
    d = pathlib.Path(config_dir).expanduser().absolute()
    if not d.is_dir():
        raise ValueError(f"--config-dir {config_dir}: there is no such folder")
    allowed = f"it may hold only the folders {', '.join(g + '/' for g in CONFIG_GROUPS)} of .yaml files"
    keys, group_names = C.keys(), set(groups(conf_dir)) | set(CONFIG_GROUPS)
    for entry in sorted(d.iterdir()):
        if entry.is_dir():
            if entry.name not in CONFIG_GROUPS:
                raise ValueError(f"--config-dir {config_dir}: {entry.name}/ is not one of mjvar's config groups; "
                                 + allowed)
        elif entry.suffix in (".yaml", ".yml"):
            raise ValueError(f"--config-dir {config_dir}: {entry.name} would be a primary config beside mjvar's "
                             "conf/config.yaml; " + allowed)
    for group in CONFIG_GROUPS:
        folder = d / group
        if not folder.is_dir():
            continue
        for f in sorted(folder.iterdir()):
            where = f"--config-dir {config_dir}: {group}/{f.name}"
            if f.is_dir():
                raise ValueError(f"{where}/ is a nested config group; " + allowed)
            if f.suffix not in (".yaml", ".yml"):
                continue
            try:
                text = f.read_text(encoding="utf-8")
                content = OmegaConf.to_container(OmegaConf.create(text), resolve=False) if text.strip() else {}
            except (OSError, UnicodeDecodeError, yaml.YAMLError, OmegaConfBaseException, RecursionError) as e:
                raise ValueError(f"{where} cannot be read as YAML ({_one_line(e)[:200]})") from None
            if not isinstance(content, dict):
                raise ValueError(f"{where} holds a {type(content).__name__}; a config file is a mapping of keys")
            package = _package_of(text)
            if package not in (None, "_global_", "_group_", group):
                raise ValueError(f"{where}: @package {package} is not allowed: it must be _global_ or {group} (the "
                                 "default)")
            content = dict(content)
            if "defaults" in content:
                _check_defaults(where, group, content.pop("defaults"))
            try:
                _check_tree(where, content, "" if package == "_global_" else f"{group}.", keys, group_names)
            except ValueError as e:
                raise (e if str(e).startswith(where) else ValueError(f"{where}: {e}")) from None
    return d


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
    keys = C.keys()
    for k in params:
        if str(k).startswith(("hydra", "+", "~")) or not (k in keys or "." not in str(k)):
            raise ValueError(f"hydra.sweeper.params sweeps {k!r}; allowed: mjvar's keys and config groups")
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
    check_run_state(run_dir, path, state, cfg)


def check_run_state(run_dir: pathlib.Path, path: pathlib.Path, state, cfg: TrainConfig) -> None:
    """A run the job will continue: its whole checkpoint the trainer's (of this
    configuration) and its run log's rows those of generations 1 .. the checkpoint's,
    checked here because the job rewrites the run log once it has the checkpoint."""
    from mjvar.store import checkpoint as ckpt
    from mjvar.store.runlog import kept_rows
    ckpt.check_state(path, state, cfg)
    jsonl = run_dir / "progress.jsonl"
    if jsonl.exists() and state["steps"] < cfg.step_budget:   # a finished run is left as it is
        kept_rows(jsonl, state["generation"])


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
            saved = read_json(run_json)
        except ValueError as e:
            raise ckpt.CheckpointError(f"{_one_line(e)}; it must be the run's configuration as mjvar.train "
                                       "wrote it") from None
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
    check_run_state(run_dir, path, state, cfg)
    return cfg


NAME_MAX, PATH_MAX = 255, 4096   # bytes of one path component and of a whole path (Linux)


def check_path(path, key: str) -> None:
    """ValueError for a path no file system takes: a component over NAME_MAX bytes or a
    path over PATH_MAX (open() would raise ENAMETOOLONG in the middle of a run)."""
    raw = os.fsencode(str(pathlib.Path(path).expanduser().absolute()))
    if len(raw) >= PATH_MAX:
        raise ValueError(f"{key}: the path has {len(raw)} bytes; allowed: under {PATH_MAX}")
    for part in raw.split(b"/"):
        if len(part) > NAME_MAX:
            raise ValueError(f"{key}: the path's part {os.fsdecode(part)[:40]!r}... has {len(part)} bytes; allowed: "
                             f"at most {NAME_MAX} per folder or file name")


def check_can_create(path: pathlib.Path, key: str) -> None:
    """ValueError unless the directory `path` exists or can be made (probed by making and
    removing a directory beside where it would go: permissions alone do not say it, e.g.
    for root under /proc)."""
    from mjvar.settings import UsageError
    from mjvar.apps.cli import check_writable_dir
    check_path(path, key)
    try:
        check_writable_dir(path, key)
    except UsageError as e:
        raise ValueError(str(e)) from None


def _resume_path(value, where: str) -> pathlib.Path:
    text = "" if value is None else str(value)
    if not text.strip():
        raise ValueError(f"resume={text!r}{where}: resume= takes the run directory to continue (resume=DIR); for a "
                         "fresh run leave resume= out")
    check_path(text, f"resume={text[:60]}")
    return pathlib.Path(text)


# -- all of it -------------------------------------------------------------------------------------
def train_jobs(args: Sequence[str], multirun: bool, validate: bool = True,
               config_dir: Optional[pathlib.Path] = None) -> List[Job]:
    """Every job of `python -m mjvar.train [-m] [--config-dir DIR] <args>` checked as above
    (`validate=False`: only steps 1 and 2, for --cfg). The first problem raises (see the
    module's doc)."""
    conf_dir = pathlib.Path(resource("conf"))
    parsed = check_override_keys(args, conf_dir, config_dir)
    hydra_args = [o.input_line for o in parsed if o.is_hydra_override()]
    hydra_keys = [o.key_or_group for o in parsed if o.is_hydra_override()]
    jobs: List[Job] = []
    from mjvar.tasks.dmc import hydra_options   # task=dmc:<domain>-<task> while composing
    with hydra_private.initialize_with_config_dir(str(conf_dir), None if config_dir is None else str(config_dir),
                                                  JOB_NAME), hydra_options():
        pristine = _compose([])
        launcher = [a for a in hydra_args if a.startswith("hydra/launcher=")]
        if any(k.startswith("hydra.launcher.") for k in hydra_keys):   # its keys, before they are composed
            check_launcher_keys(_compose(launcher), hydra_keys)
        if multirun:
            master = _compose([o.input_line for o in parsed if not o.is_sweep_override()])
            check_hydra_config(master, pristine, hydra_keys)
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
            check_hydra_config(cfg, pristine, hydra_keys, where)
            if not validate:
                continue
            try:
                app = _app_container(cfg)
                run_dir = _run_dir(cfg, multirun, num)
                check_path(run_dir, "hydra.sweep.dir/hydra.sweep.subdir" if multirun else "hydra.run.dir")
                if app.get("resume") is not None:
                    resumed = _resume_path(app["resume"], where)
                    given = any(k in ("hydra.run.dir", "hydra.sweep.dir", "hydra.sweep.subdir") for k in hydra_keys)
                    # resume= writes its job's log into the run itself (nothing of Hydra's in the
                    # current folder): mjvar.train adds hydra.run.dir=<run> hydra.output_subdir=null
                    jobs.append(Job(list(overrides), check_resume(resumed), resumed,
                                    run_dir if given or multirun else resumed, resume=True))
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


# the values of MUJOCO_GL dm_control takes (dm_control/_render/constants.py); another one is a
# traceback at its import
MUJOCO_GL_VALUES = ("glfw", "on", "enable", "enabled", "true", "1", "", "egl", "osmesa", "off", "disable",
                    "disabled", "false", "0")


def check_environment() -> None:
    gl = os.environ.get("MUJOCO_GL")
    if gl is not None and gl not in MUJOCO_GL_VALUES:
        raise ValueError(f"MUJOCO_GL={gl!r} is not allowed: it must be egl, osmesa, glfw or disable (or unset)")


def check_flags(ns) -> None:
    """ValueError for a flag of Hydra's that would take mjvar.train off its own
    conf/config.yaml (another primary config could set anything of Hydra's)."""
    if ns.config_name not in (None, CONFIG_NAME):
        raise ValueError(f"--config-name {ns.config_name}: mjvar.train composes its own conf/{CONFIG_NAME}.yaml; "
                         "allowed: leave it out, and add options with --config-dir DIR (folders "
                         f"{', '.join(g + '/' for g in CONFIG_GROUPS)})")
    if ns.multirun and ns.cfg:
        raise ValueError("-m and --cfg cannot be given together; allowed: --cfg job (one job's config) or -m (run the "
                         "sweep)")
    if ns.config_path is not None:
        raise ValueError(f"--config-path {ns.config_path}: mjvar.train composes its own conf/; allowed: --config-dir "
                         f"DIR to add options of its groups ({', '.join(CONFIG_GROUPS)})")


def preflight(argv) -> List[str]:
    """The whole command line of `python -m mjvar.train` checked before Hydra starts (every
    override, a --config-dir's files, every job's config, every job's directory): a
    problem is one line on stderr and exit status 2, with nothing written. Light on
    purpose: it imports neither torch nor the trainer, so a refused command ends in about
    a second. Returns the overrides mjvar.train adds to the command line (a resume's
    log goes into the run it continues)."""
    try:   # first, and before refused_in_one_line's imports (mujoco itself fails on a bad MUJOCO_GL)
        check_environment()
    except ValueError as e:
        print(f"mjvar.train: configuration error: {e}", file=sys.stderr)
        sys.exit(2)
    with refused_in_one_line():
        ns = hydra_private.args_parser().parse_args(argv)
        check_flags(ns)
        config_dir = None if ns.config_dir is None else check_config_dir(ns.config_dir, pathlib.Path(resource("conf")))
        if ns.help or ns.hydra_help or ns.info or ns.shell_completion:
            check_override_keys(ns.overrides, pathlib.Path(resource("conf")), config_dir)
            return []   # Hydra's own screens
        jobs = train_jobs(ns.overrides, ns.multirun, validate=not ns.cfg, config_dir=config_dir)
    if len(jobs) == 1 and jobs[0].resume and not ns.multirun and jobs[0].hydra_dir == jobs[0].run_dir:
        from mjvar.apps.cli import _quote
        return [f"hydra.run.dir={_quote(jobs[0].run_dir.absolute())}", "hydra.output_subdir=null"]
    return []


@contextlib.contextmanager
def refused_in_one_line():
    """A bad configuration, checkpoint or busy run directory ends the command in one line
    with exit status 2 (before Hydra starts, and again in the job)."""
    from mjvar.store.checkpoint import CheckpointError
    from mjvar.store.runlog import RunLogError
    try:
        yield
    except (CheckpointError, RunDirError, RunLogError) as e:
        print(f"mjvar.train: {e}", file=sys.stderr)
        sys.exit(2)
    except ValueError as e:
        print(f"mjvar.train: configuration error: {e}", file=sys.stderr)
        sys.exit(2)
