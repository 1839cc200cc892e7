"""Settings declared once: a key of a tool's or a library object's settings is a
dataclass field made by :func:`key`, holding its default, the line `--help` shows and
the rule its value obeys beyond its type (`ge`, `le`, `even`, `choices`).
:func:`check_values` holds an instance to those rules and :func:`rule_of` states them in
words, so a help text and its check cannot disagree. The library's value objects
(`EvalSettings`, `RenderSettings`) check themselves with it in `__post_init__`; the
command line (`mjvar.apps.cli`) checks overrides and prints `--help` with it. A value
that breaks a rule is a :class:`UsageError`: one line naming the key, the value and what
is allowed."""
from __future__ import annotations

import dataclasses
import math
import numbers
import sys
import typing
from typing import Any, Dict, List


class UsageError(ValueError):
    """A command line that cannot run: the message names the key or value and what is
    allowed; the entry point prints it in one line and exits with status 2."""


def help_of(field: dataclasses.Field) -> str:
    return field.metadata.get("help", "")


def key(default=dataclasses.MISSING, help: str = "", *, ge=None, le=None, even: bool = False,
        choices: Optional[Sequence[str]] = None, why: str = "", **kw):
    """A dataclass field of a tool's config: its default, the line `--help` shows for it,
    and the rule its value obeys beyond its type (see :func:`rule_of`): `ge`/`le`
    bounds (numbers: finite too), `even`, `choices` (the allowed strings); `why` is
    said after the rule when a value breaks it."""
    if isinstance(default, list):
        kw["default_factory"] = lambda d=tuple(default): list(d)
    elif default is not dataclasses.MISSING:
        kw["default"] = default
    rule = dict(ge=ge, le=le, even=even, choices=tuple(choices) if choices else None, why=why)
    return dataclasses.field(metadata={"help": help, "rule": rule}, **kw)


# -- the schema's keys -------------------------------------------------------------------------
def fields_of(schema) -> Dict[str, dataclasses.Field]:
    return {f.name: f for f in dataclasses.fields(schema)}


def hints_of(schema) -> Dict[str, Any]:
    return typing.get_type_hints(schema)


def is_list(tp) -> bool:
    return typing.get_origin(tp) in (list, List)


def _kind(tp) -> str:
    """What a value of type `tp` must be, in words."""
    args = typing.get_args(tp)
    if typing.get_origin(tp) is typing.Union and type(None) in args:
        inner = [a for a in args if a is not type(None)][0]
        return f"{_kind(inner)} or null"
    if is_list(tp):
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


def _base(tp):
    """The non-None type of an Optional."""
    args = typing.get_args(tp)
    if typing.get_origin(tp) is typing.Union and type(None) in args:
        return [a for a in args if a is not type(None)][0]
    return tp


def rule_of(schema, name: str) -> str:
    """What a value of `schema`'s key `name` must be, in words: its type and rule."""
    f, tp = fields_of(schema)[name], hints_of(schema)[name]
    r = f.metadata.get("rule", {})
    if r.get("choices"):
        text = "one of " + ", ".join(r["choices"])
    else:
        text = _kind(_base(tp))
        lo, hi = r.get("ge"), r.get("le")
        if _base(tp) is float and (lo is not None or hi is not None):
            text = "a finite number"
        if lo is not None and hi is not None:
            text += f" in [{lo}, {hi}]"
        elif lo is not None:
            text += f" >= {lo}"
        elif hi is not None:
            text += f" <= {hi}"
        if r.get("even"):
            text += ", even"
    if _base(tp) is not tp:
        text += " or null"
    return text


def _breaks(rule: dict, v) -> bool:
    if v is None:
        return False
    if rule.get("choices") and v not in rule["choices"]:
        return True
    if not _is_number(v):
        return False
    lo, hi = rule.get("ge"), rule.get("le")
    if (lo is not None or hi is not None) and not math.isfinite(v):
        return True
    return (lo is not None and v < lo) or (hi is not None and v > hi) or bool(rule.get("even") and v % 2)


def _is_number(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, (bool, np_bool()))


def np_bool():
    """numpy's bool type when numpy is loaded (it is no number here), else bool."""
    np = sys.modules.get("numpy")
    return np.bool_ if np is not None else bool


def _type_ok(tp, v) -> bool:
    """`v` (not None) is a value of the plain type `tp` (lists and strings: as OmegaConf made them)."""
    if tp is bool:
        return isinstance(v, (bool, np_bool()))
    if tp is int:
        return isinstance(v, numbers.Integral) and _is_number(v)
    if tp is float:
        return _is_number(v)
    return True


def check_value(schema, name: str, v, error=None, shown=dataclasses.MISSING) -> None:
    """UsageError (or `error`, a subclass) unless `v` obeys the type and rule of
    `schema`'s key `name`: `<name>=<v> is not allowed: it must be <rule>[ (why)]`
    (`shown`: the value as the user gave it, if not `v`)."""
    f, tp = fields_of(schema)[name], hints_of(schema)[name]
    ok_none = v is None and _base(tp) is not tp
    if not ok_none and (not _type_ok(_base(tp), v) or _breaks(f.metadata.get("rule", {}), v)):
        why = f.metadata.get("rule", {}).get("why")
        shown = v if shown is dataclasses.MISSING else shown
        raise (error or UsageError)(f"{name}={shown!r} is not allowed: it must be {rule_of(schema, name)}"
                                    + (f" ({why})" if why else ""))


def check_values(obj, error=None) -> None:
    """:func:`check_value` for every key of the dataclass instance `obj`."""
    for name in fields_of(type(obj)):
        check_value(type(obj), name, getattr(obj, name), error)


def part_of(obj, schema):
    """The `schema` instance made of `obj`'s keys of the same names (a tool's config
    -> the library settings it extends)."""
    return schema(**{f.name: getattr(obj, f.name) for f in dataclasses.fields(schema)})


def keys_help(schema) -> str:
    lines = ["== Keys (key=value) =="]
    for name, f in fields_of(schema).items():
        lines.append(f"  {name:<13} {help_of(f)}")
        lines.append(f"  {'':<13} ({rule_of(schema, name)}; default {_default_text(f)})")
    return "\n".join(lines)
