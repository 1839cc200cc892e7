"""Writing files so that a crash or a kill never leaves a half-written one behind."""
from __future__ import annotations

import os
import pathlib
import tempfile

TMP_SUFFIX = ".tmp"


def atomic_write(path, write_fn) -> None:
    """Write through a temporary file in the same directory, then rename over `path`,
    so a crash mid-write never leaves a truncated file behind."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=TMP_SUFFIX, dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write_fn(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def remove_stale_temporaries(folder, names) -> list:
    """Delete what a killed atomic_write of one of `names` left in `folder` (a process
    killed with -9 cannot clean up after itself); returns the removed paths."""
    folder = pathlib.Path(folder)
    removed = []
    for name in names:
        for tmp in folder.glob(f"{name}.*{TMP_SUFFIX}"):
            tmp.unlink()
            removed.append(tmp)
    return removed
