"""What mjvar's entry points share: the `key=value` command lines of the smaller ones
(bench, fidelity), and one way to end on the failures a user meets outside the code's
control (a kernel that cannot be built or loaded, a damaged file, a busy run directory, a
full or read-only disk): one line on stderr and an exit status, never a traceback."""
from __future__ import annotations

import sys
from typing import Callable, Dict, Iterable, Sequence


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
