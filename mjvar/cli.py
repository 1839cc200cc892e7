"""What mjvar's entry points share: one command-line convention, and one way to end on
the failures a user meets outside the code's control.

**The command line.** Every tool (`train`, `evaluate`, `report`, `render`, `bench`,
`fidelity`) is a Hydra app: `key=value` overrides of a typed config, `--help` listing the
keys, `--cfg job` printing the composed config, `-m` running one job per value of a
sweep. The smaller tools (:func:`hydra_app`) take a structured config (a dataclass
registered in Hydra's ConfigStore) and write nothing of Hydra's own: no output
directory, no `.hydra/`, no log file (`hydra.run.dir=.`, `hydra.output_subdir=null`,
`hydra/job_logging=none`, `hydra/hydra_logging=none`; a multirun's `multirun.yaml`
goes to a temporary directory removed at the end). Their overrides are checked before
Hydra composes anything, with Hydra's own parser and OmegaConf's type checks on the
dataclass, so an unknown key or a bad value is one line naming it and what is allowed,
with exit status 2, before any compute (Hydra's own errors are tracebacks, status 1).
List-valued keys keep their forms: `run=[a,b]`, `run=a,b` (outside `-m`, where Hydra
alone would call it ambiguous) and `run=a run=b` all mean the list; under `-m`,
`run=a,b` is a sweep, one job per run.

**Failures outside the code's control** (a kernel that cannot be built or loaded, a
damaged file, a busy run directory, a full or read-only disk): :func:`run_guarded`
ends them in one line on stderr and an exit status, never a traceback."""
from __future__ import annotations

import dataclasses
import itertools
import os
import pathlib
import shutil
import sys
import tempfile
import typing
from typing import Any, Callable, Dict, List, Optional, Sequence

FLAGS_HELP = """== Flags ==
  --help, -h        this help
  --cfg job         print the composed config (with your overrides) instead of running
  -m, --multirun    one job per value of each swept key (key=a,b), e.g. one per run
  --hydra-help      Hydra's own flags"""


class UsageError(ValueError):
    """A command line that cannot run: the message names the key or value and what is
    allowed; the entry point prints it in one line and exits with status 2."""


def help_of(field: dataclasses.Field) -> str:
    return field.metadata.get("help", "")


def key(default=dataclasses.MISSING, help: str = "", **kw):
    """A dataclass field of a tool's config, with the line `--help` shows for it."""
    if isinstance(default, list):
        kw["default_factory"] = lambda d=tuple(default): list(d)
    elif default is not dataclasses.MISSING:
        kw["default"] = default
    return dataclasses.field(metadata={"help": help}, **kw)


# -- the schema's keys -------------------------------------------------------------------------
def _fields(schema) -> Dict[str, dataclasses.Field]:
    return {f.name: f for f in dataclasses.fields(schema)}


def _hints(schema) -> Dict[str, Any]:
    return typing.get_type_hints(schema)


def _is_list(tp) -> bool:
    return typing.get_origin(tp) in (list, List)


def _kind(tp) -> str:
    """What a value of type `tp` must be, in words."""
    args = typing.get_args(tp)
    if typing.get_origin(tp) is typing.Union and type(None) in args:
        inner = [a for a in args if a is not type(None)][0]
        return f"{_kind(inner)} or null"
    if _is_list(tp):
        return f"a list of {_kind(args[0])[2:]}s ([a,b] or a,b)" if args else "a list"
    return {int: "an integer", float: "a number", bool: "true or false", str: "a string"}.get(tp, str(tp))


def _default_text(field: dataclasses.Field) -> str:
    if field.default_factory is not dataclasses.MISSING:
        v = field.default_factory()
    else:
        v = field.default
    if v is None:
        return "null"
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, list):
        return "[" + ",".join(map(str, v)) + "]"
    return str(v)


def keys_help(schema) -> str:
    hints = _hints(schema)
    lines = ["== Keys (key=value) =="]
    for name, f in _fields(schema).items():
        lines.append(f"  {name:<13} {help_of(f)}")
        lines.append(f"  {'':<13} ({_kind(hints[name])}; default {_default_text(f)})")
    return "\n".join(lines)


# -- checking the command line before Hydra ----------------------------------------------------
def _quote(value) -> str:
    """`value` as a quoted string of Hydra's override grammar."""
    return "'" + str(value).replace("\\", "\\\\").replace("'", "\\'") + "'"


def _as_list(value) -> list:
    return list(value) if isinstance(value, (list, tuple)) else [value]


def _list_text(values) -> str:
    return "[" + ",".join(_quote(v) for v in values) + "]"


@dataclasses.dataclass
class CommandLine:
    """The checked command line: the overrides Hydra gets, and every job's typed config."""
    overrides: List[str]        # as Hydra is to get them
    jobs: List[Any]             # one dataclass instance per job
    multirun: bool


def check_overrides(overrides: Sequence[str], schema, multirun: bool) -> CommandLine:
    """Parse and type-check `key=value` overrides against `schema` (a dataclass): the
    translated overrides for Hydra and the typed config of every job they make.
    UsageError for an unknown key, a value of the wrong type, a sweep without -m."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    fields, hints = _fields(schema), _hints(schema)
    allowed = ", ".join(fields)
    parser = OverridesParser.create()
    passed, lists, choices = [], {}, {}   # hydra.* as given; list keys merged; key -> job values
    for arg in overrides:
        if "=" not in arg:
            raise UsageError(f"argument {arg!r} is not key=value; allowed keys: {allowed}")
        try:
            [o] = parser.parse_overrides([arg])
        except HydraException as e:
            raise UsageError(f"argument {arg!r} cannot be read: {' '.join(str(e).split())[:300]}") from None
        name = o.key_or_group
        if o.is_hydra_override():
            passed.append(arg)
            continue
        if name not in fields:
            raise UsageError(f"unknown key {name!r}; allowed keys: {allowed}")
        if o.is_delete():
            raise UsageError(f"{arg!r}: keys cannot be removed; give {name}=<value>")
        is_list = _is_list(hints[name])
        if name in choices and not is_list:
            raise UsageError(f"key {name!r} given twice")
        if o.is_sweep_override():
            if not o.is_discrete_sweep():
                raise UsageError(f"{arg!r}: only lists of values (a,b) and range() can be swept here")
            values = list(o.sweep_iterator())
            if not multirun and is_list and o.is_choice_sweep():
                values = [[x for v in values for x in _as_list(v)]]   # run=a,b: the list [a,b]
            elif not multirun:
                raise UsageError(f"{arg}: sweeping {name} over several values needs -m (multirun); "
                                 f"allowed without -m: one value")
        else:
            values = [o.value()]
        if is_list:
            values = [_as_list(v) for v in values]
            if name in lists:                                # run=a run=b: one list
                if len(values) != 1 or len(lists[name]) != 1:
                    raise UsageError(f"key {name!r} given twice with a sweep; give one sweep {name}=a,b")
                values = [lists[name][0] + values[0]]
            lists[name] = values
        for v in values:
            probe = OmegaConf.structured(schema)
            try:
                probe[name] = v
            except OmegaConfBaseException:
                shown = o.value() if len(values) == 1 and not is_list else v
                raise UsageError(f"{name}={shown!r} is not allowed: it must be {_kind(hints[name])}") from None
        choices[name] = values

    translated = list(passed)
    for name, values in choices.items():
        if _is_list(hints[name]):
            text = ",".join(_list_text(v) for v in values)
        else:
            text = ",".join("null" if v is None else _quote(v) if isinstance(v, str) else
                            str(v).lower() if isinstance(v, bool) else repr(v) for v in values)
        translated.append(f"{name}={text}")

    jobs = []
    names = list(choices)
    for combo in itertools.product(*(choices[n] for n in names)):
        cfg = OmegaConf.structured(schema)
        for n, v in zip(names, combo):
            cfg[n] = v
        jobs.append(OmegaConf.to_object(cfg))
    return CommandLine(overrides=translated, jobs=jobs, multirun=multirun)


# -- output paths ----------------------------------------------------------------------------------
def check_writable_dir(directory, what: str) -> None:
    """UsageError (`what`: the key=value it comes from) unless the directory exists or
    can be created, and files can be made in it: probed by making and removing an empty
    directory in the deepest part of the path that exists (permission bits alone do not
    say it: root passes `os.access` under /proc, where nothing can be created)."""
    directory = pathlib.Path(directory).expanduser().absolute()
    existing = next(p for p in (directory, *directory.parents) if os.path.lexists(p))
    if not existing.is_dir():
        raise UsageError(f"{what}: cannot write {directory}: {existing} is not a directory; give a path you can write")
    try:
        probe = tempfile.mkdtemp(prefix=".mjvar-probe-", dir=existing)
    except OSError as e:
        raise UsageError(f"{what}: cannot write {directory}: {e.strerror or e} in {existing}; "
                         "give a path you can write") from None
    os.rmdir(probe)


def check_writable_file(path, key: str) -> None:
    """check_writable_dir for the file `path` given as `key=path`; also UsageError when
    `path` is a directory."""
    p = pathlib.Path(path).expanduser()
    if p.is_dir():
        raise UsageError(f"{key}={path}: cannot write {p}: it is a directory; give a file name")
    check_writable_dir(p.absolute().parent, f"{key}={path}")


# -- the app -----------------------------------------------------------------------------------
def hydra_app(prog: str, schema, job: Callable[[Any], int], argv: Optional[Sequence[str]] = None, *,
              about: str = "", check: Optional[Callable[[Any], Any]] = None,
              prefix: str = "error: ", write_hint: str = "free space and run it again") -> int:
    """Run `job(config)` as a Hydra app named `prog` over the structured config `schema`;
    returns the exit status (the largest of a multirun's jobs).

    `check(config)`, if given, runs on every job's config before any job starts (and
    not for --cfg/--help): a UsageError there, as in `job`, is one line `<prog>: error: ...`
    and status 2. `job` runs inside :func:`run_guarded` (with `prefix` and `write_hint`)."""
    import hydra
    from hydra._internal.utils import get_args_parser
    from hydra.core.config_store import ConfigStore
    from omegaconf import OmegaConf

    argv = list(sys.argv[1:] if argv is None else argv)
    ns = get_args_parser().parse_args(argv)
    name = prog.rsplit(".", 1)[-1]
    informative = ns.help or ns.hydra_help or ns.info or ns.shell_completion
    try:
        line = None if informative else check_overrides(ns.overrides, schema, ns.multirun)
        if line is not None and check is not None and not ns.cfg:
            for cfg in line.jobs:
                check(cfg)
    except UsageError as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2
    overrides = set(ns.overrides)
    args = [a for a in argv if a not in overrides] + (line.overrides if line else list(ns.overrides))
    sweep_dir = None
    if ns.multirun and not any(a.startswith("hydra.sweep.dir=") for a in args):
        sweep_dir = tempfile.mkdtemp(prefix=f"mjvar-{name}-multirun-")
        args.append(f"hydra.sweep.dir={_quote(sweep_dir)}")

    help_text = "\n\n".join(filter(None, [about.strip(), keys_help(schema), FLAGS_HELP,
                                          "== Config (defaults, with your overrides) ==\n$CONFIG"]))
    cs = ConfigStore.instance()
    cs.store(name=f"_{name}_schema", node=schema)
    cs.store(name=name, node={
        "defaults": [f"_{name}_schema", {"override hydra/job_logging": "none"},
                     {"override hydra/hydra_logging": "none"}, "_self_"],
        "hydra": {"run": {"dir": "."}, "output_subdir": None, "job": {"chdir": False},
                  "help": {"app_name": prog, "header": "", "footer": "",
                           "template": help_text.replace("${", "\\${")}}})
    statuses = []

    @hydra.main(config_path=None, config_name=name, version_base="1.3")
    def _main(cfg):
        obj = OmegaConf.to_object(cfg)

        def one():
            try:
                return job(obj)
            except UsageError as e:
                print(f"{prog}: error: {e}", file=sys.stderr)
                return 2
        statuses.append(run_guarded(prog, one, prefix=prefix, write_hint=write_hint))

    saved = sys.argv
    sys.argv = [prog, *args]
    try:
        _main()
    except SystemExit as e:      # Hydra ends --help and its own errors with sys.exit
        return e.code if isinstance(e.code, int) else 0 if e.code is None else 1
    finally:
        sys.argv = saved
        if sweep_dir is not None:
            shutil.rmtree(sweep_dir, ignore_errors=True)
    return max(statuses, default=0)


def run_guarded(prog: str, fn: Callable[[], int], prefix: str = "error: ",
                write_hint: str = "free space and run it again") -> int:
    """fn()'s exit status; the failures above as one line `<prog>: <prefix><what>` and
    status 2 (nothing could run) or 1 (a write failed part-way; `write_hint` says what next)."""
    try:
        return fn()
    except Exception as e:
        # imported only now: importing mujoco (through _native) before `fn` has chosen its
        # OpenGL backend would fix PyOpenGL's platform too early (mjvar.render's fallback)
        from mjvar._native import KernelError
        from mjvar.checkpoint import CheckpointError
        from mjvar.fileio import WRITE_ERRORS, RunDirBusy
        from mjvar.runlog import RunLogError
        if isinstance(e, (KernelError, CheckpointError, RunDirBusy, RunLogError)):
            print(f"{prog}: {prefix}{e}", file=sys.stderr)
            return 2
        if isinstance(e, OSError) and e.errno in WRITE_ERRORS:
            print(f"{prog}: {prefix}cannot write {e.filename}: {e.strerror}; {write_hint}", file=sys.stderr)
            return 1
        raise
