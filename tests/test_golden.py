"""Refactoring must not change results: a fixed Hopper and a fixed Humanoid run, started from
the command line as a user starts them, give the same bytes as the code of 2026-12-17
(commit 785bddc) gave, before the redesign of issue 18.

What is pinned, as SHA-256 digests of canonical bytes:
- every row of progress.jsonl without its timing columns (wall_s, steps_per_s), as JSON with
  Python's exact float repr;
- the arrays of best.npz (parameters and observation normaliser), dtype, shape and bytes;
- the ES centre in checkpoint.pt.
A digest that moves means results moved: find out why before touching the pins.
"""
import hashlib
import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from mjvar.store import checkpoint as ckpt

pytestmark = pytest.mark.slow   # two training runs from the command line
REPO = pathlib.Path(__file__).resolve().parents[1]
TIMING = {"wall_s", "steps_per_s"}

RUNS = {
    # name: (overrides, digests of progress rows, best.npz arrays, ES centre)
    "hopper": (("task=hopper", "es.pop_size=6", "task.hidden=8", "es.max_steps=3000", "es.seed=3"),
               "8a77ef010cfeed730ce987c9a9d853a3874f6cf04c34c8fa73f70b12f581a1cd",
               "d527faaa19786f9ae32fc6235e0504ce706e3f317caffb113f99ad5486ffcbbe",
               "ea0964330b585d9349d72313c1c5bf29c97816373c753d5cdeee3910735e6871"),
    "humanoid": (("task=humanoid", "es.pop_size=4", "task.hidden=8", "es.max_steps=1500", "es.seed=1",
                  "noise.action=0.05"),
                 "2622b311ed2af49a411a14aa3d13767ca0c231b99641272957ff8af99b56e752",
                 "9c3b55a10e07a26a3be7045b2b24f8a008425cf45610d4d49dcb4a1a7392f78e",
                 "9a7df5399a86f717673178aa4b0be50f433c350d9de00aa59b155cc7e241df3e"),
}


def _array_bytes(a: np.ndarray) -> bytes:
    a = np.ascontiguousarray(a)
    return f"{a.dtype.str}{a.shape}".encode() + a.tobytes()


def digests(run_dir: pathlib.Path):
    rows = [json.loads(line) for line in (run_dir / "progress.jsonl").read_text().splitlines() if line.strip()]
    rows = [{k: v for k, v in sorted(r.items()) if k not in TIMING} for r in rows]
    progress = hashlib.sha256(json.dumps(rows, sort_keys=True).encode()).hexdigest()
    best = ckpt.load_controller(run_dir / "best.npz")
    h = hashlib.sha256(_array_bytes(np.asarray(best.params)))
    norm = best.normalizer
    h.update(repr((float(norm.count), float(norm.std_floor), float(norm.clip))).encode())
    h.update(_array_bytes(np.asarray(norm.sum)) + _array_bytes(np.asarray(norm.sumsq)))
    state = ckpt.load_checkpoint(run_dir / "checkpoint.pt")
    centre = hashlib.sha256(_array_bytes(np.asarray(state["es"]["center"]))).hexdigest()
    return progress, h.hexdigest(), centre


def train(tmp_path, name):
    run_dir = tmp_path / name
    env = dict(os.environ, MUJOCO_GL="disable")
    r = subprocess.run([sys.executable, "-m", "mjvar.train", *RUNS[name][0], "log.console=false",
                        "parallel.workers=1", f"hydra.run.dir={run_dir}"],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    return run_dir


@pytest.mark.parametrize("name", sorted(RUNS))
def test_a_fixed_run_gives_the_bytes_it_gave_before_the_redesign(tmp_path, name):
    got = digests(train(tmp_path, name))
    want = RUNS[name][1:]
    assert got == want, f"{name}: digests moved (progress rows, best.npz, ES centre): {got}"
