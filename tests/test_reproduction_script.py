"""scripts/reproduction.py's bookkeeping of long sweeps across machines: `collect` keeps
the committed rows of runs trained elsewhere, and `park` / `unpark` carry an unfinished
run's resumable state in a committed archive, from which it resumes to the bytes of the
run that was never interrupted."""
import csv
import io
import pathlib
import shutil
import signal
import subprocess
import sys
import tarfile
import time

import numpy as np
import pytest

from mjvar.store import parking

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "reproduction.py"


def _script(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True,
                          timeout=600)


@pytest.mark.slow
def test_collect_keeps_the_committed_rows_of_runs_the_sweep_does_not_hold(tmp_path):
    """Two runs collected together, and the same two collected on 'two machines' (the
    second sweep holds only one run; the first run's rows are in the committed results):
    the same runs.csv and curves.csv, byte for byte."""
    from test_evaluate import OVERRIDES, make_run
    sweep = tmp_path / "sweep"
    for seed in (0, 1):
        make_run(sweep / f"hopper_ea_seed{seed}", [o for o in OVERRIDES if not o.startswith("es.seed")]
                 + [f"es.seed={seed}"])
    both = tmp_path / "both"
    r = _script("collect", f"sweep={sweep}", f"out={both}")
    assert r.returncode == 0, r.stderr
    # machine 1 trained seed 1 and committed it; machine 2 has only seed 0's run
    only1, only0 = tmp_path / "only1", tmp_path / "only0"
    only1.mkdir(), only0.mkdir()
    shutil.copytree(sweep / "hopper_ea_seed1", only1 / "hopper_ea_seed1")
    shutil.copytree(sweep / "hopper_ea_seed0", only0 / "hopper_ea_seed0")
    merged = tmp_path / "merged"
    assert _script("collect", f"sweep={only1}", f"out={merged}").returncode == 0
    r = _script("collect", f"sweep={only0}", f"out={merged}")
    assert r.returncode == 0, r.stderr
    assert "2 runs, 2 finished (1 of them kept from the committed results" in r.stdout
    for name in ("runs.csv", "curves.csv"):
        assert (merged / name).read_bytes() == (both / name).read_bytes(), name
    assert sorted(p.name for p in (merged / "evaluations").iterdir()) == ["hopper_ea_seed0.json", "hopper_ea_seed1.json"]
    # a run that is in the sweep replaces its committed row (here: the same run again)
    assert _script("collect", f"sweep={only0}", f"out={merged}").returncode == 0
    with open(merged / "runs.csv") as f:
        assert [r["run"] for r in csv.DictReader(f)] == ["hopper_ea_seed0", "hopper_ea_seed1"]


@pytest.mark.slow
def test_a_parked_run_resumes_on_a_fresh_machine_to_the_uninterrupted_runs_bytes(tmp_path):
    from test_reliability import KILL_ARGS, _result, _train_cli as _train
    ref = tmp_path / "ref"
    p = _train(f"hydra.run.dir={ref}", *KILL_ARGS)
    assert p.wait(timeout=300) == 0, p.stderr.read()
    # machine 1: the run is cut after a few checkpoints and parked
    sweep = tmp_path / "machine1" / "sweep"
    run = sweep / "hopper_ea_seed0"
    p = _train(f"hydra.run.dir={run}", *KILL_ARGS)
    deadline = time.time() + 120
    while not (run / "checkpoint.pt").exists() and time.time() < deadline and p.poll() is None:
        time.sleep(0.05)
    time.sleep(0.3)
    assert p.poll() is None, "the run finished before it could be cut; make it longer"
    p.send_signal(signal.SIGKILL)
    p.wait()
    results = tmp_path / "docs" / "sweep"
    archive = tmp_path / "docs" / "parked" / "sweep.tar.gz"
    r = _script("park", f"sweep={sweep}", f"out={results}", f"archive={archive}")
    assert r.returncode == 0, r.stderr
    assert "1 unfinished runs parked (hopper_ea_seed0)" in r.stdout
    first = archive.read_bytes()
    assert _script("park", f"sweep={sweep}", f"out={results}", f"archive={archive}").returncode == 0
    assert archive.read_bytes() == first                     # deterministic: re-parking changes nothing
    with tarfile.open(archive) as tar:
        names = tar.getnames()
    assert "hopper_ea_seed0/checkpoint.pt" in names and "hopper_ea_seed0/progress.jsonl" in names
    assert not any("/tb/" in n or n.endswith("progress.csv") for n in names)
    shutil.rmtree(tmp_path / "machine1")                     # machine 1 is gone
    # machine 2: unpark, resume
    fresh = tmp_path / "machine2" / "sweep"
    r = _script("unpark", f"sweep={fresh}", f"archive={archive}")
    assert r.returncode == 0, r.stderr
    assert "1 parked runs unpacked (hopper_ea_seed0)" in r.stdout
    p = _train(f"resume={fresh / 'hopper_ea_seed0'}")
    assert p.wait(timeout=300) == 0, p.stderr.read()
    a, b = _result(ref), _result(fresh / "hopper_ea_seed0")
    assert a[0] == b[0]                                      # every generation's row
    for x, y in zip(a[1:], b[1:]):
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y)
        else:
            assert x == y
    # a run directory that is there is never overwritten
    before = (fresh / "hopper_ea_seed0" / "checkpoint.pt").read_bytes()
    r = _script("unpark", f"sweep={fresh}", f"archive={archive}")
    assert "0 parked runs unpacked (every parked run is already there)" in r.stdout
    assert (fresh / "hopper_ea_seed0" / "checkpoint.pt").read_bytes() == before


def _fake_run(folder, name, checkpoint=True):
    d = folder / name
    (d / ".hydra").mkdir(parents=True)
    for f in ("run.json", "best.npz", "progress.jsonl", "progress.csv", ".hydra/config.yaml"):
        (d / f).write_text(f"{name} {f}\n")
    if checkpoint:
        (d / "checkpoint.pt").write_bytes(b"state")
    (d / "tb").mkdir()
    (d / "tb" / "events.out.tfevents.1").write_bytes(b"events")
    return d


def test_park_leaves_out_the_runs_the_results_hold_and_removes_an_empty_archive(tmp_path):
    sweep, results = tmp_path / "sweep", tmp_path / "results"
    for name in ("a_seed0", "a_seed1", "a_seed2"):
        _fake_run(sweep, name)
    _fake_run(sweep, "no_checkpoint", checkpoint=False)
    (results / "evaluations").mkdir(parents=True)
    (results / "evaluations" / "a_seed1.json").write_text("{}")       # collected: finished and evaluated
    archive = tmp_path / "parked" / "sweep.tar.gz"
    assert parking.park(sweep, results, archive) == ["a_seed0", "a_seed2"]
    with tarfile.open(archive) as tar:
        assert tar.getnames() == [f"a_seed{s}/{f}" for s in (0, 2)
                                  for f in ("run.json", "checkpoint.pt", "best.npz", "progress.jsonl", ".hydra/config.yaml")]
    for s in (0, 2):
        (results / "evaluations" / f"a_seed{s}.json").write_text("{}")
    assert parking.park(sweep, results, archive) == []
    assert not archive.exists()


@pytest.mark.parametrize("member", ["../outside/run.json", "/abs/run.json", "run.json", "a_seed0/tb/events",
                                    "a_seed0/../../x/run.json"])
def test_unpark_refuses_an_archive_that_is_not_a_parked_sweep_in_one_line_unpacking_nothing(tmp_path, member):
    archive = tmp_path / "bad.tar.gz"
    with tarfile.open(archive, "w:gz") as tar:
        for name in ("a_seed0/run.json", member):
            info = tarfile.TarInfo(name)
            info.size = 2
            tar.addfile(info, io.BytesIO(b"{}"))
    sweep = tmp_path / "sweep"
    r = _script("unpark", f"sweep={sweep}", f"archive={archive}")
    assert r.returncode == 1
    (line,) = r.stderr.strip().splitlines()
    assert line.startswith(f"reproduction.py: {archive}: member {member!r} is not a parked run's file")
    assert not sweep.exists() or not any(sweep.iterdir())
    (tmp_path / "junk.tar.gz").write_bytes(b"not gzip")
    r = _script("unpark", f"sweep={sweep}", f"archive={tmp_path / 'junk.tar.gz'}")
    assert r.returncode == 1 and "not a parked sweep" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_the_script_names_a_missing_key_and_an_absent_archive(tmp_path):
    r = _script("park", f"sweep={tmp_path}")
    assert r.returncode == 1 and "reproduction.py park: missing out=" in r.stderr
    r = _script("unpark", f"sweep={tmp_path}", f"archive={tmp_path / 'none.tar.gz'}")
    assert r.returncode == 0 and "nothing parked" in r.stdout


def test_collect_refuses_a_sweep_with_no_runs_before_writing_anything(tmp_path):
    out = tmp_path / "out"
    r = _script("collect", f"sweep={tmp_path / 'none'}", f"out={out}")
    assert r.returncode == 1 and r.stderr.strip() == f"reproduction.py: {tmp_path / 'none'}: no such sweep directory"
    (tmp_path / "empty" / "not_a_run").mkdir(parents=True)
    r = _script("collect", f"sweep={tmp_path / 'empty'}", f"out={out}")
    assert r.returncode == 1 and r.stderr.strip().startswith(f"reproduction.py: no runs under {tmp_path / 'empty'} (")
    assert not out.exists()


def test_claims_regenerates_the_committed_results_byte_for_byte(tmp_path):
    """`claims` written to a fresh folder gives the committed claims.json, claims.md,
    tables.md, provenance.json and every figure, byte for byte, and REPRODUCTION.md's
    blocks as committed."""
    out, doc = tmp_path / "reproduction", tmp_path / "REPRODUCTION.md"
    out.mkdir()
    shutil.copy(ROOT / "REPRODUCTION.md", doc)
    prov = ROOT / "docs" / "reproduction" / "provenance.json"
    shutil.copy(prov, out / "provenance.json")        # kept as committed where there is no full history
    r = _script("claims", f"out={out}", f"doc={doc}")
    assert r.returncode == 0, r.stderr
    rep = ROOT / "docs" / "reproduction"
    names = ["claims.json", "claims.md", "tables.md", "provenance.json"] + sorted(p.name for p in rep.glob("*.png"))
    assert {p.name for p in out.iterdir()} == set(names)
    differ = [n for n in names if (out / n).read_bytes() != (rep / n).read_bytes()]
    assert not differ, f"regenerated differently: {differ}"
    assert doc.read_bytes() == (ROOT / "REPRODUCTION.md").read_bytes()


def test_provenance_writes_the_historys_first_commits(tmp_path):
    from mjvar.analysis import provenance
    r = _script("provenance", f"out={tmp_path}")
    if provenance.from_git(ROOT) is None:
        assert r.returncode != 0 and r.stderr.strip().count("\n") == 0 and "no full git history" in r.stderr
        return
    assert r.returncode == 0, r.stderr
    written = (tmp_path / "provenance.json").read_text()
    assert written == (ROOT / "docs" / "reproduction" / "provenance.json").read_text()
    rules = __import__("json").loads(written)["rules"]
    assert rules["round 2"]["time"] < rules["round 3 amendment"]["time"]
