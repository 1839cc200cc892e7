"""Writing files so that a crash or a kill never leaves a half-written one behind."""
from __future__ import annotations

import errno
import fcntl
import os
import pathlib
import tempfile

TMP_SUFFIX = ".tmp"
# what a full or read-only disk raises: told to the user in one line, not as a traceback
WRITE_ERRORS = (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM)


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


class RunDirBusy(RuntimeError):
    """Another process is writing the run directory."""


class RunDirLock:
    """An exclusive lock on a run directory for as long as a run writes it (`flock` on
    `.mjvar.lock`: the operating system drops it when the process dies, so a killed run
    never leaves a stale lock behind)."""

    NAME = ".mjvar.lock"

    def __init__(self, run_dir):
        path = pathlib.Path(run_dir) / self.NAME
        self._f = open(path, "a+")
        try:
            fcntl.flock(self._f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._f.seek(0)
            holder = self._f.read().strip() or "?"
            self._f.close()
            raise self._busy(run_dir, holder) from None
        self._f.seek(0)
        self._f.truncate()
        self._f.write(str(os.getpid()))
        self._f.flush()

    @staticmethod
    def _busy(run_dir, holder) -> RunDirBusy:
        return RunDirBusy(f"{run_dir} is being written by another mjvar run (pid {holder}); wait for it to "
                          "finish, or give this run another directory")

    @classmethod
    def check_free(cls, run_dir) -> None:
        """RunDirBusy if a run holds the directory's lock now; probed through a read-only
        open, so nothing is created or written (a start that is refused later must not
        have touched the directory)."""
        path = pathlib.Path(run_dir) / cls.NAME
        if not path.is_file():
            return
        with open(path) as f:
            try:
                fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise cls._busy(run_dir, f.read().strip() or "?") from None
            fcntl.flock(f.fileno(), fcntl.LOCK_UN)

    def release(self) -> None:
        if not self._f.closed:
            fcntl.flock(self._f.fileno(), fcntl.LOCK_UN)
            self._f.close()
