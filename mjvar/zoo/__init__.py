"""Pretrained controllers shipped with mjvar: one evolved controller per robot, with its
provenance, so that a controller can be watched and tested before anything is trained.

    python -m mjvar.view controller=zoo:hopper
    python -m mjvar.evaluate controller=zoo:hopper
    python -m mjvar.render controller=zoo:walker2d
    python -m mjvar.ivscan controller=zoo:halfcheetah

    import mjvar
    controller = mjvar.zoo.load("hopper")          # an mjvar.store.checkpoint.Controller
    mjvar.zoo.provenance("hopper")["behaviour"]    # {"class": "walks", ...}

Each controller is an ordinary controller file (``<robot>.npz``, the format of a run's
``best.npz``) beside ``provenance.json``, which says for each robot where the controller
came from: the command that evolved it, the commit, the seed, the step budget (and the
paper's), its scores under mjvar.evaluate's tests, and its behaviour class
(``mjvar.analysis.behaviour``). ``scripts/make_zoo.py`` writes both from the chosen runs;
``tests/test_zoo.py`` re-measures what provenance.json states.

:func:`controller_file` is the one place where a tool turns its ``controller=`` value into
a file: ``zoo:NAME`` names a packaged controller, anything else is a path.
"""
from __future__ import annotations

import functools
import json
import pathlib
from typing import Dict, Tuple

from mjvar.settings import UsageError

HERE = pathlib.Path(__file__).resolve().parent
PREFIX = "zoo:"
PROVENANCE = HERE / "provenance.json"


@functools.lru_cache(maxsize=None)
def _entries() -> Dict[str, dict]:
    return json.loads(PROVENANCE.read_text())["controllers"]


def names() -> Tuple[str, ...]:
    """The robots that have a controller in the zoo, in the order of provenance.json."""
    return tuple(_entries())


def _check(name: str) -> str:
    if name not in _entries():
        raise UsageError(f"{PREFIX}{name} is not in mjvar's zoo; allowed: "
                         f"{', '.join(PREFIX + n for n in names())}")
    return name


def path(name: str) -> pathlib.Path:
    """The controller file of robot `name` (UsageError naming the zoo's robots if none)."""
    return HERE / _entries()[_check(name)]["file"]


def provenance(name: str) -> dict:
    """Where zoo:`name` came from (a copy of its provenance.json entry)."""
    return json.loads(json.dumps(_entries()[_check(name)]))


def load(name: str):
    """The zoo's controller of robot `name`, an :class:`mjvar.store.checkpoint.Controller`."""
    from mjvar.store.checkpoint import load_controller
    return load_controller(path(name))


def is_zoo(value) -> bool:
    """True when a ``controller=`` value names a zoo controller (``zoo:NAME``)."""
    return isinstance(value, str) and value.startswith(PREFIX)


def controller_file(value) -> pathlib.Path:
    """A ``controller=`` value as a file: ``zoo:NAME`` -> the packaged controller of NAME,
    anything else -> that path (``~`` expanded). UsageError for an unknown zoo name;
    whether a path exists is the caller's check."""
    if is_zoo(value):
        return path(value[len(PREFIX):])
    return pathlib.Path(value).expanduser()


def output_place(value) -> Tuple[pathlib.Path, str]:
    """(folder, stem) of what a tool writes "beside the controller" for a ``controller=``
    value: a file's own folder and stem; for ``zoo:NAME`` the current directory and
    ``zoo_NAME`` (the installed package is no place for a user's results)."""
    if is_zoo(value):
        return pathlib.Path("."), "zoo_" + _check(value[len(PREFIX):])
    p = pathlib.Path(value).expanduser()
    return p.parent, p.stem


__all__ = ["PREFIX", "names", "path", "provenance", "load", "is_zoo", "controller_file", "output_place"]
