"""Parking: the resumable state of a sweep's unfinished runs as one small archive that can be
committed, so that a long sweep outlives the machine it ran on.

A sweep's compact results (docs/reproduction/<sweep>/) hold only *finished, evaluated* runs;
a run still training lives only in outputs/, which a fresh machine does not have. `park`
packs, for every run of the sweep that the results do not hold yet, exactly what resuming
needs: run.json, checkpoint.pt, best.npz, progress.jsonl and .hydra/ (TensorBoard's event
file and progress.csv are rebuilt from progress.jsonl on resume; a half-written last line
of progress.jsonl is dropped by the resume, as after a kill). `unpark` puts them back into
a sweep directory, never over a run directory that is already there. A resumed run is the
run that was never interrupted, bit for bit (tests/test_reproduction_script.py).

The archive is deterministic (sorted members, zero timestamps, no owner): parking the same
state twice gives the same bytes, so re-parking an unchanged sweep changes nothing in git.
"""
from __future__ import annotations

import gzip
import io
import pathlib
import shutil
import tarfile
from typing import Iterable, List

from mjvar.store.fileio import atomic_write

FILES = ("run.json", "checkpoint.pt", "best.npz", "progress.jsonl")
FOLDERS = (".hydra",)


class ParkingError(ValueError):
    """An archive that is not a parked sweep, or that would write outside its sweep."""


def _members(run: pathlib.Path) -> List[pathlib.Path]:
    files = [run / f for f in FILES if (run / f).is_file()]
    for d in FOLDERS:
        if (run / d).is_dir():
            files += sorted(p for p in (run / d).rglob("*") if p.is_file())
    return files


def unfinished_runs(sweep: pathlib.Path, results: pathlib.Path) -> List[pathlib.Path]:
    """The run directories of `sweep` with a checkpoint whose evaluation the committed
    results (`results/evaluations/<run>.json`) do not hold yet."""
    sweep, results = pathlib.Path(sweep), pathlib.Path(results)
    runs = sorted(c.parent for c in sweep.glob("*/checkpoint.pt") if (c.parent / "run.json").is_file())
    return [r for r in runs if not (results / "evaluations" / f"{r.name}.json").is_file()]


def park(sweep, results, archive) -> List[str]:
    """Writes `archive` (a .tar.gz) with the resumable state of every run of `sweep` that
    `results` does not hold; removes `archive` when there is none. Returns the runs' names."""
    sweep, archive = pathlib.Path(sweep), pathlib.Path(archive)
    runs = unfinished_runs(sweep, results)
    if not runs:
        if archive.exists():
            archive.unlink()
        return []
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w", format=tarfile.PAX_FORMAT) as tar:
        for run in runs:
            for path in _members(run):
                data = path.read_bytes()
                info = tarfile.TarInfo(path.relative_to(sweep).as_posix())
                info.size, info.mtime, info.mode = len(data), 0, 0o644
                tar.addfile(info, io.BytesIO(data))
    def write(raw):
        with gzip.GzipFile(fileobj=raw, mode="wb", mtime=0, filename="") as gz:
            gz.write(buf.getvalue())
    atomic_write(archive, write)
    return [r.name for r in runs]


def _checked(tar: tarfile.TarFile, archive) -> Iterable[tarfile.TarInfo]:
    allowed = set(FILES)
    for m in tar.getmembers():
        parts = pathlib.PurePosixPath(m.name).parts
        if (not m.isfile() or m.name.startswith("/") or ".." in parts or len(parts) < 2
                or not (parts[1] in allowed and len(parts) == 2 or parts[1] in FOLDERS)):
            raise ParkingError(f"{archive}: member {m.name!r} is not a parked run's file "
                               f"(allowed: <run>/{{{','.join(FILES)}}} and <run>/.hydra/*); nothing was unpacked")
        yield m


def unpark(archive, sweep) -> List[str]:
    """Unpacks the parked runs of `archive` into `sweep`, skipping every run whose directory
    already exists there (a live or newer state is never overwritten). Returns the names
    of the runs unpacked."""
    archive, sweep = pathlib.Path(archive), pathlib.Path(sweep)
    try:
        tar = tarfile.open(archive, mode="r:gz")
    except (tarfile.TarError, OSError, EOFError) as e:
        raise ParkingError(f"{archive}: not a parked sweep (a .tar.gz written by `park`): "
                           f"{' '.join(str(e).split())}") from None
    with tar:
        members = list(_checked(tar, archive))
        runs = sorted({pathlib.PurePosixPath(m.name).parts[0] for m in members})
        fresh = [r for r in runs if not (sweep / r).exists()]
        for run in fresh:
            # each run is written whole beside its place, then renamed into it: a kill
            # leaves either no run directory or a complete one
            tmp = sweep / f".{run}.unpark"
            if tmp.exists():
                shutil.rmtree(tmp)
            for m in members:
                parts = pathlib.PurePosixPath(m.name).parts
                if parts[0] == run:
                    dest = tmp.joinpath(*parts[1:])
                    dest.parent.mkdir(parents=True, exist_ok=True)
                    dest.write_bytes(tar.extractfile(m).read())
            tmp.rename(sweep / run)
    return fresh
