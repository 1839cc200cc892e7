"""Fault-injection counts (tried / held): every byte flip of a real checkpoint and controller
file; kill -9 at random moments of real runs, resumed until done, against an
uninterrupted run; and the hostile inputs of scripts/hostile_inputs.py (every entry point,
the Python API, the Gymnasium adapter).
    python scripts/fault_counts.py [flips] [kills] [hostile]     (default: all three)"""
import json, os, pathlib, signal, subprocess, sys, tempfile, time
import numpy as np
os.environ.setdefault("MUJOCO_GL", "disable")   # the hostile API cases import dm_control; nothing here renders
REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
from mjvar.store.checkpoint import load_checkpoint, load_controller, CheckpointError
PARTS = sys.argv[1:] or ["flips", "kills", "hostile"]
tmp = pathlib.Path(tempfile.mkdtemp())
env = dict(os.environ, MUJOCO_GL="disable")
ARGS = ["es.pop_size=4", "task.hidden=4", "es.max_steps=40000", "log.checkpoint_every=1", "log.console=false", "parallel.workers=1"]
def cli(*a): return subprocess.Popen([sys.executable, "-m", "mjvar.train", *a], env=env, cwd=str(REPO), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
ref = tmp / "ref"; assert cli(f"hydra.run.dir={ref}", *ARGS).wait() == 0
if "hostile" in PARTS:
    sys.path.insert(0, str(REPO / "scripts"))
    import hostile_inputs
    tried, held, failed = hostile_inputs.run_all(ref, tmp / "hostile")
    for name, why in failed: print(f"  not held: {name}: {why}")
    print(f"hostile inputs: {tried} tried, {held} held")
# 1. byte flips of a real checkpoint and controller
if "flips" in PARTS:
    data = (ref / "checkpoint.pt").read_bytes(); bad = tmp / "bad.pt"; refused = 0
    for i in range(len(data)):
        b = bytearray(data); b[i] ^= 0x01; bad.write_bytes(bytes(b))
        try: load_checkpoint(bad)
        except CheckpointError: refused += 1
    print(f"checkpoint byte flips: {len(data)} tried, {refused} refused")
    data = (ref / "best.npz").read_bytes(); bad = tmp / "bad.npz"; refused = same = 0
    c = load_controller(ref / "best.npz")
    for i in range(len(data)):
        b = bytearray(data); b[i] ^= 0x01; bad.write_bytes(bytes(b))
        try:
            d = load_controller(bad)
            same += np.array_equal(d.params, c.params) and d.meta == c.meta
        except ValueError: refused += 1
    print(f"controller byte flips: {len(data)} tried, {refused} refused, {same} read back identical, {len(data)-refused-same} silently different")
# 2. kill -9
if "kills" not in PARTS: sys.exit(0)
def result(run):
    rows = [json.loads(x) for x in (run / "progress.jsonl").read_text().splitlines()]
    for r in rows: r.pop("wall_s"); r.pop("steps_per_s")
    return rows, load_controller(run / "best.npz").params.tolist(), load_checkpoint(run / "checkpoint.pt")["es"]["center"].tolist()
R = result(ref); rng = np.random.default_rng(1); kills = runs_ok = 0; nruns = 6
for k in range(nruns):
    run = tmp / f"k{k}"; p = cli(f"hydra.run.dir={run}", *ARGS)
    for _ in range(5):
        time.sleep(rng.uniform(1.5, 4.0))
        if p.poll() is not None: break
        p.send_signal(signal.SIGKILL); p.wait(); kills += 1
        p = cli(f"resume={run}") if (run / "checkpoint.pt").exists() else cli(f"hydra.run.dir={run}", *ARGS)
    assert p.wait() == 0, p.stderr.read()
    runs_ok += result(run) == R
print(f"kill -9: {kills} kills over {nruns} runs; {runs_ok}/{nruns} resumed runs identical to the uninterrupted one")
