"""The one registry of robots: every name mjvar can build a task of.

As dm_control's suite collects its domains (`SUITE.add` in each domain file), each
built-in robot's module registers its spec here (`SPEC = registry.add(RobotSpec(...),
"paper")`), a user's robot registers when its YAML file is read (mjvar.tasks.user), and
the dm_control suite's tasks are names of the form `dmc:<domain>-<task>` (mjvar.tasks.dmc),
made on first use. Everything that lists robots reads `names()`: the five of the paper
are `names("paper")`, in the paper's order.

The registry holds the specs only; it builds nothing and imports neither dm_control nor
the kernel.
"""
from __future__ import annotations

import threading
from typing import Dict, Optional, Tuple

PAPER = "paper"     # the tag of the paper's five robots
# the order of the paper's figures (its robots' registration order is its tables')
FIGURE_ORDER = ("hopper", "halfcheetah", "ant", "walker2d", "humanoid")
from mjvar.tasks.dmc import PREFIX as DMC_PREFIX   # noqa: E402  (no dm_control import: its tasks' names only)

_lock = threading.Lock()
_specs: Dict[str, object] = {}
_tags: Dict[str, frozenset] = {}
# a user's robot: the definition it was registered from (its YAML's `robot` block with the
# MJCF's absolute path), which files that name the robot carry along (run.json, best.npz)
_definitions: Dict[str, dict] = {}
_titles: Dict[str, str] = {}


def title(name: str) -> str:
    """A robot's name as a title (Gymnasium's ids: mjvar/HalfCheetah-v0)."""
    with _lock:
        return _titles.get(name) or name.capitalize()


def add(spec, *tags: str, definition: Optional[dict] = None, replace: bool = False, title: Optional[str] = None):
    """Register `spec` under `spec.name` (with `tags`); returns it. The same spec again
    is a no-op; another spec under a registered name is refused (ValueError), but for a
    user robot registered again with `replace` (its task file edited and read anew)."""
    with _lock:
        have = _specs.get(spec.name)
        if have is not None and have != spec and not (replace and spec.name in _definitions):
            raise ValueError(f"task={spec.name!r} is already a robot of mjvar "
                             f"({'a built-in one' if PAPER in _tags[spec.name] else 'registered before'}, "
                             "of another definition); give your robot another name")
        _specs[spec.name] = spec
        _tags[spec.name] = _tags.get(spec.name, frozenset()) | frozenset(tags)
        if definition is not None:
            _definitions[spec.name] = definition
        if title is not None:
            _titles[spec.name] = title
    return spec


def names(tag: Optional[str] = None) -> Tuple[str, ...]:
    """The registered names (with `tag`: those so tagged), in the order of registration."""
    with _lock:
        return tuple(n for n in _specs if tag is None or tag in _tags[n])


def definition(name: str) -> Optional[dict]:
    """A user robot's definition (None for a built-in robot or a dm_control task)."""
    with _lock:
        d = _definitions.get(name)
    return None if d is None else dict(d)


def allowed() -> str:
    """What a task name may be, in the words of the errors."""
    return (f"{', '.join(names())}, {DMC_PREFIX}<domain>-<task> (a dm_control suite task, e.g. "
            f"{DMC_PREFIX}walker-walk), or a robot of your own (--config-dir DIR task=NAME with "
            "DIR/task/NAME.yaml; mjvar.tasks.load('DIR/task/NAME.yaml'))")


def get(name: str):
    """The spec of task `name`: a registered robot, or a dm_control suite task
    (`dmc:<domain>-<task>`, registered on first use). ValueError naming what is allowed."""
    if not isinstance(name, str):
        raise ValueError(f"task={name!r} is not a task name; allowed: {allowed()}")
    with _lock:
        spec = _specs.get(name)
    if spec is not None:
        return spec
    if name.startswith(DMC_PREFIX):
        from mjvar.tasks import dmc
        return add(dmc.spec_of(name), "dmc")
    raise ValueError(f"unknown robot {name!r}; allowed: {allowed()}")
