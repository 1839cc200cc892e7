"""The `key=value` command lines of mjvar's smaller entry points (bench, fidelity)."""
from __future__ import annotations

from typing import Dict, Iterable, Sequence


def key_values(argv: Sequence[str], keys: Iterable[str]) -> Dict[str, str]:
    """{key: value} of `key=value` arguments; ValueError naming the argument and the keys
    allowed for anything else."""
    keys = list(keys)
    out = {}
    for arg in argv:
        if "=" not in arg:
            raise ValueError(f"argument {arg!r} is not key=value; keys: {', '.join(keys)}")
        k, v = arg.split("=", 1)
        if k not in keys:
            raise ValueError(f"unknown key {k!r}; allowed: {', '.join(keys)}")
        out[k] = v
    return out
