"""Writing files so that a crash or a kill never leaves a half-written one behind."""
from __future__ import annotations

import errno
import fcntl
import json
import os
import pathlib
import stat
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
    except BaseException as e:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(e, OSError) and e.filename is None:
            # a write or fsync of the open file (a full disk) names no file: name the one written
            raise OSError(e.errno, e.strerror, str(path)) from None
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


# -- JSON, read one way by every reader of mjvar's files -----------------------------------------
MAX_JSON_DEPTH = 32   # mjvar's own files nest 6 levels at most (a checkpoint's state tree)


def _depth(value) -> int:
    """How deep `value` (parsed JSON) nests its lists and objects, counted without recursion."""
    deepest, stack = 0, [(value, 1)]
    while stack:
        node, level = stack.pop()
        if isinstance(node, (dict, list)):
            deepest = max(deepest, level)
            if level > MAX_JSON_DEPTH:
                break
            stack.extend((v, level + 1) for v in (node.values() if isinstance(node, dict) else node))
    return deepest


def loads_json(text, what: str):
    """The JSON value of `text` (str or bytes), read as every mjvar tool reads its files:
    a ValueError naming `what` (one line) for text that is not UTF-8 JSON, or that nests
    deeper than MAX_JSON_DEPTH levels (Python's parser, and every tree walk after it,
    would end in a RecursionError)."""
    try:
        if isinstance(text, (bytes, bytearray)):
            text = bytes(text).decode("utf-8")
        value = json.loads(text)
    except RecursionError:
        raise ValueError(f"{what} nests deeper than {MAX_JSON_DEPTH} levels; mjvar's files nest at most "
                         f"{MAX_JSON_DEPTH}: it is not a file mjvar wrote") from None
    except (ValueError, UnicodeDecodeError) as e:
        raise ValueError(f"{what} is not JSON ({' '.join(str(e).split())[:200]})") from None
    if _depth(value) > MAX_JSON_DEPTH:
        raise ValueError(f"{what} nests deeper than {MAX_JSON_DEPTH} levels; mjvar's files nest at most "
                         f"{MAX_JSON_DEPTH}: it is not a file mjvar wrote")
    return value


def read_json(path, what: str = None):
    """loads_json of the file `path` (`what` defaults to its path); OSError as open raises it."""
    path = pathlib.Path(path)
    return loads_json(path.read_bytes(), what or str(path))


# -- the run directory ---------------------------------------------------------------------------
class RunDirError(RuntimeError):
    """A run directory mjvar cannot use: another run writes it, or something in it is not
    what mjvar writes there (a link out of it, a folder where a file belongs)."""


class RunDirBusy(RunDirError):
    """Another process is writing the run directory."""


# what mjvar (and Hydra, for a run's job) writes in a run directory: name -> "file" or "folder"
RUN_DIR_ENTRIES = {".mjvar.lock": "file", "checkpoint.pt": "file", "best.npz": "file", "run.json": "file",
                   "progress.jsonl": "file", "progress.csv": "file", "train.log": "file",
                   "evaluation.json": "file", "evaluation.csv": "file",
                   "tb": "folder", ".hydra": "folder"}


def check_run_dir(run_dir) -> None:
    """RunDirError unless every entry of RUN_DIR_ENTRIES in `run_dir` is absent or is what
    mjvar writes there: a regular file or a folder, never a symbolic link (mjvar writes
    only inside its run directory; a link would lead its writes out of it)."""
    run_dir = pathlib.Path(run_dir)
    for name, kind in RUN_DIR_ENTRIES.items():
        path = run_dir / name
        try:
            mode = os.lstat(path).st_mode
        except FileNotFoundError:
            continue
        except OSError as e:
            raise RunDirError(f"{path} cannot be read ({e.strerror}); give the run another directory") from None
        if stat.S_ISLNK(mode):
            raise RunDirError(f"{path} is a symbolic link (to {os.readlink(path)}); mjvar writes only inside its run "
                              "directory: remove the link, or give the run another directory")
        ok = stat.S_ISDIR(mode) if kind == "folder" else stat.S_ISREG(mode)
        if not ok:
            what = "a folder" if stat.S_ISDIR(mode) else "not a regular file"
            raise RunDirError(f"{path} is {what if kind == 'file' else 'not a folder'}, where mjvar keeps its "
                              f"{name} {kind}; remove it, or give the run another directory")


def open_in_run_dir(path, flags: int, mode: int = 0o644) -> int:
    """os.open of a file in a run directory that never follows a symbolic link (O_NOFOLLOW):
    RunDirError for a link, instead of writing where it leads."""
    try:
        return os.open(path, flags | os.O_NOFOLLOW | os.O_CLOEXEC, mode)
    except OSError as e:
        if e.errno == errno.ELOOP:
            raise RunDirError(f"{path} is a symbolic link; mjvar writes only inside its run directory: remove "
                              "the link, or give the run another directory") from None
        raise


def append_text(path, text: str) -> None:
    """Append `text` to the file `path` in a run directory (created if absent), never
    through a symbolic link."""
    fd = open_in_run_dir(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT)
    try:
        with os.fdopen(fd, "a", newline="") as f:
            f.write(text)
    except OSError as e:
        if e.filename is None:
            raise OSError(e.errno, e.strerror, str(path)) from None
        raise


class RunDirLock:
    """An exclusive lock on a run directory for as long as a run writes it (`flock` on
    `.mjvar.lock`: the operating system drops it when the process dies, so a killed run
    never leaves a stale lock behind)."""

    NAME = ".mjvar.lock"

    def __init__(self, run_dir):
        path = pathlib.Path(run_dir) / self.NAME
        if path.is_dir() and not path.is_symlink():
            raise RunDirError(f"{path} is a folder, where mjvar keeps its {self.NAME} file; remove it, or give "
                              "the run another directory")
        # never through a link: the pid would be written wherever it leads
        self._f = os.fdopen(open_in_run_dir(path, os.O_RDWR | os.O_CREAT), "r+")
        try:
            fcntl.flock(self._f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._f.seek(0)
            holder = self._f.read().strip() or "?"
            self._f.close()
            raise self._busy(run_dir, holder) from None
        try:
            self._f.seek(0)
            self._f.truncate()
            self._f.write(str(os.getpid()))
            self._f.flush()
        except OSError as e:
            self._f.close()
            raise OSError(e.errno, e.strerror, str(path)) from None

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
        check_run_dir(run_dir)
        if not path.is_file():
            return
        with os.fdopen(open_in_run_dir(path, os.O_RDONLY), "r") as f:
            try:
                fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise cls._busy(run_dir, f.read().strip() or "?") from None
            fcntl.flock(f.fileno(), fcntl.LOCK_UN)

    def release(self) -> None:
        if not self._f.closed:
            fcntl.flock(self._f.fileno(), fcntl.LOCK_UN)
            self._f.close()
