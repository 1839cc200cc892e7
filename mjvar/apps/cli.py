"""What mjvar's entry points share: one command-line convention, and one way to end on
the failures a user meets outside the code's control.

**The command line.** Every tool (`train`, `evaluate`, `report`, `render`, `bench`,
`fidelity`) takes `key=value` overrides in Hydra's grammar, `--help` listing the keys,
`--cfg job` printing the composed config, `-m` running one job per value of a sweep.
`train` is an `@hydra.main` app (its run directories are Hydra's). The smaller tools
(:func:`hydra_app`) take a structured config (a dataclass registered in Hydra's
ConfigStore) composed by Hydra's public Compose API (`hydra.initialize`,
`hydra.compose`), once per job, so they write nothing of Hydra's: no output directory,
no `.hydra/`, no log file; their jobs run one after the other in the process.

**Each key stated once.** A field of a tool's schema is made by `mjvar.settings.key`: its
default, the line `--help` shows, and the rule its value obeys beyond its type;
`--help` prints those rules and the checks hold values to them, so the help text and the
check cannot disagree (a library value object built from the same fields, `EvalSettings`,
`RenderSettings`, runs the same check in its `__post_init__`). Overrides are checked before any job starts, with Hydra's own
parser and OmegaConf's type checks on the dataclass, so an unknown key or a bad value is
one line naming it and what is allowed, with exit status 2, before any compute (Hydra's
own errors are tracebacks, status 1). List-valued keys keep their forms: `run=[a,b]`,
`run=a,b` (outside `-m`, where Hydra alone would call it ambiguous) and `run=a run=b`
all mean the list; under `-m`, `run=a,b` is a sweep, one job per run.

**Failures outside the code's control** (a kernel that cannot be built or loaded, a
damaged file, a busy run directory, a full or read-only disk): :func:`run_guarded`
ends them in one line on stderr and an exit status, never a traceback."""
from __future__ import annotations

import argparse
import dataclasses
import itertools
import os
import pathlib
import re
import sys
import tempfile
import textwrap
from typing import Any, Callable, Dict, List, Optional, Sequence

from mjvar.settings import (UsageError, check_value, check_values, fields_of, hints_of, is_list, key, keys_help,
                            rule_of)

HYDRA_VERSION_BASE = "1.3"
FLAGS_HELP = """== Flags ==
  --help, -h        this help
  --cfg job         print the composed config (with your overrides) instead of running
  -m, --multirun    one job per value of each swept key (key=a,b), e.g. one per run"""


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
    """The checked command line: each job's overrides (no sweeps left) and its config."""
    job_overrides: List[List[str]]   # as Hydra's Compose API gets them, one list per job
    jobs: List[Any]                  # one dataclass instance per job, composed by Hydra
    multirun: bool


def check_overrides(overrides: Sequence[str], schema, multirun: bool) -> CommandLine:
    """Parse and type-check `key=value` overrides against `schema` (a dataclass): the
    translated overrides for Hydra and the typed config of every job they make.
    UsageError for an unknown key, a value of the wrong type, a sweep without -m."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    fields, hints = fields_of(schema), hints_of(schema)
    allowed = ", ".join(fields)
    parser = OverridesParser.create()
    lists, choices = {}, {}   # list keys merged; key -> the values of its jobs
    for arg in overrides:
        if "=" not in arg:
            raise UsageError(f"argument {arg!r} is not key=value; allowed keys: {allowed}")
        try:
            [o] = parser.parse_overrides([arg])
        except HydraException as e:
            raise UsageError(f"argument {arg!r} cannot be read: {' '.join(str(e).split())[:300]}") from None
        name = o.key_or_group
        if o.is_hydra_override():
            raise UsageError(f"{arg!r}: Hydra's own settings do not apply here (these tools write nothing "
                             f"of Hydra's and run their jobs in this process); allowed keys: {allowed}")
        if name not in fields:
            raise UsageError(f"unknown key {name!r}; allowed keys: {allowed}")
        if o.is_delete():
            raise UsageError(f"{arg!r}: keys cannot be removed; give {name}=<value>")
        listed = is_list(hints[name])
        if (o.is_add() or o.is_force_add()) and not listed:   # +run=a adds to a list (a list form)
            raise UsageError(f"{arg!r}: {name} already exists (+ adds a key, and these tools take only their own); "
                             f"give {arg.lstrip('+')}")
        listed = is_list(hints[name])
        if name in choices and not listed:
            raise UsageError(f"key {name!r} given twice")
        if o.is_sweep_override():
            if not o.is_discrete_sweep():
                raise UsageError(f"{arg!r}: only lists of values (a,b) and range() can be swept here")
            values = list(o.sweep_iterator())
            if not multirun and listed and o.is_choice_sweep():
                values = [[x for v in values for x in _as_list(v)]]   # run=a,b: the list [a,b]
            elif not multirun:
                raise UsageError(f"{arg}: sweeping {name} over several values needs -m (multirun); "
                                 f"allowed without -m: one value")
        else:
            values = [o.value()]
        if listed:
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
                shown = o.value() if len(values) == 1 and not listed else v
                raise UsageError(f"{name}={shown!r} is not allowed: it must be {rule_of(schema, name)}") from None
            if not listed:
                check_value(schema, name, probe[name], shown=o.value() if len(values) == 1 else v)
        choices[name] = values

    names = list(choices)
    per_job = [[f"{n}={_override_text(hints[n], v)}" for n, v in zip(names, combo)]
               for combo in itertools.product(*(choices[n] for n in names))]
    return CommandLine(job_overrides=per_job, jobs=[compose_job(schema, o) for o in per_job],
                       multirun=multirun)


def _override_text(tp, v) -> str:
    """One value as Hydra's override grammar reads it back exactly."""
    if is_list(tp):
        return _list_text(v)
    if v is None:
        return "null"
    if isinstance(v, str):
        return _quote(v)
    if isinstance(v, bool):
        return str(v).lower()
    return repr(v)


def compose_job(schema, overrides: Sequence[str]):
    """The instance of `schema` Hydra composes from `overrides` (one job's, no sweeps):
    Hydra's Compose API over the schema registered in its ConfigStore, then OmegaConf's
    `to_object` (so the dataclass's own `__post_init__` check runs on it)."""
    from hydra import compose, initialize
    from hydra.core.config_store import ConfigStore
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    name = f"mjvar_{schema.__module__}.{schema.__qualname__}".replace(".", "_")
    ConfigStore.instance().store(name=name, node=schema)
    outer = GlobalHydra.instance()      # a caller's own Hydra (a test's, a notebook's) stays as it was
    saved = outer.hydra if outer.is_initialized() else None
    outer.clear()
    try:
        with initialize(config_path=None, version_base=HYDRA_VERSION_BASE, job_name=name):
            cfg = compose(config_name=name, overrides=list(overrides))
    finally:
        if saved is not None:
            GlobalHydra.instance().initialize(saved)
    return OmegaConf.to_object(cfg)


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
class _Flags(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(f"{message}; allowed flags: --help, --cfg job, -m")


def parse_flags(argv: Sequence[str]) -> argparse.Namespace:
    """The flags of the convention (FLAGS_HELP) and the overrides, in order."""
    p = _Flags(add_help=False, allow_abbrev=False)
    p.add_argument("-h", "--help", action="store_true")
    p.add_argument("-c", "--cfg", choices=["job"])
    p.add_argument("-m", "--multirun", action="store_true")
    p.add_argument("overrides", nargs="*")
    return p.parse_args(list(argv))


def about_of(prog: str, doc: str) -> str:
    """The head of a tool's `--help`, from its module docstring (the one place its usage
    is written): `python -m <prog>: ` and the docstring's first paragraph, then every line
    of the docstring that shows a command (`    python -m ...`)."""
    first = " ".join(doc.strip().split("\n\n")[0].split())
    first = re.sub(r"^`?python -m [\w.]+`?:\s*", "", first)
    examples = [ln for ln in doc.splitlines() if ln.startswith("    python -m ")]
    return "\n\n".join(filter(None, [textwrap.fill(f"python -m {prog}: {first}", 88), "\n".join(examples)]))


def usage_text(prog: str, schema, about: str = "") -> str:
    """`--help` of the tool: `about`, then every key with its type, rule and default."""
    return "\n\n".join(filter(None, [about.strip(), keys_help(schema), FLAGS_HELP]))


def hydra_app(prog: str, schema, job: Callable[[Any], int], argv: Optional[Sequence[str]] = None, *,
              about: str = "", check: Optional[Callable[[Any], Any]] = None,
              prefix: str = "error: ", write_hint: str = "free space and run it again") -> int:
    """Run `job(config)` for every job of the command line `argv` (default: sys.argv[1:])
    over the structured config `schema`, one after the other; returns the exit status
    (the largest of a multirun's jobs).

    `check(config)`, if given, runs on every job's config before any job starts (and
    not for --cfg/--help): a UsageError there, as in `job`, is one line `<prog>: error: ...`
    and status 2. `job` runs inside :func:`run_guarded` (with `prefix` and `write_hint`)."""
    from omegaconf import OmegaConf

    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        ns = parse_flags(argv)
        if ns.help:
            print(usage_text(prog, schema, about))
            print("\n== Config (defaults, with your overrides) ==")
            line = check_overrides(ns.overrides, schema, ns.multirun)
            print(OmegaConf.to_yaml(OmegaConf.structured(line.jobs[0])), end="")
            return 0
        line = check_overrides(ns.overrides, schema, ns.multirun)
        if ns.cfg:
            for cfg in line.jobs:
                print(OmegaConf.to_yaml(OmegaConf.structured(cfg)), end="")
            return 0
        if check is not None:
            for cfg in line.jobs:
                check(cfg)
    except UsageError as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2
    statuses = []
    for cfg in line.jobs:
        def one(cfg=cfg):
            try:
                return job(cfg)
            except UsageError as e:
                print(f"{prog}: error: {e}", file=sys.stderr)
                return 2
        statuses.append(run_guarded(prog, one, prefix=prefix, write_hint=write_hint))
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
        from mjvar.kernel.native import KernelError
        from mjvar.store.checkpoint import CheckpointError
        from mjvar.store.fileio import WRITE_ERRORS, RunDirError
        from mjvar.store.runlog import RunLogError
        if isinstance(e, (KernelError, CheckpointError, RunDirError, RunLogError)):
            print(f"{prog}: {prefix}{e}", file=sys.stderr)
            return 2
        if isinstance(e, OSError) and e.errno in WRITE_ERRORS:
            print(f"{prog}: {prefix}cannot write {e.filename}: {e.strerror}; {write_hint}", file=sys.stderr)
            return 1
        raise
