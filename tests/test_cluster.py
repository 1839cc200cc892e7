"""mjvar on real clusters: a one-node Slurm (scripts/cluster/slurm.sh) and a Ray cluster of
three nodes on this machine (scripts/cluster/ray.sh). Marked `cluster`; each test skips when
its cluster is not running (`.ci/run` starts both before the suite and stops them after).

Promises: a sweep through `hydra/launcher=submitit_slurm` ends exactly as through the local
launcher, also when one of its jobs is cancelled and the same command is run again, and when
a time limit shorter than the run requeues it; a job that ends without a result is one line
naming its run and the command that resumes the sweep (with or without Slurm accounting);
a Ray run ends exactly as a local one on three nodes, also when a node is lost with or
without a free CPU for a replacement; `parallel.address=null` never joins a running cluster.
"""
import json
import os
import pathlib
import re
import shlex
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
import pytest

from mjvar.store.checkpoint import load_checkpoint, load_controller

pytestmark = pytest.mark.cluster

REPO = pathlib.Path(__file__).resolve().parents[1]
STATE = pathlib.Path(os.environ.get("MJVAR_CLUSTER_DIR", REPO / ".cluster"))
SLURM_CONF = STATE / "slurm" / "slurm.conf"
RAY_STATE = STATE / "ray"
# experiment 1's preset at a tiny scale: hopper, R-EA, both posture-noise conditions, one seed
# the tiny preset's budget: about 12 s of an idle core per run, long enough that a job seen
# at its second generation is still running when `scancel` reaches it (20 000 steps, 2.5 s,
# finished before the cancel on an idle machine)
# 250 000 steps: the cancelled run's remainder after its second generation (about 16 s here)
# must outlast KillWait (5 s), or the run ends between the SIGTERM and the SIGKILL; at
# 100 000 (4.6 s of training) CI once saw it finish 4.5 s after its SIGTERM
PRESET_STEPS = 250000
PRESET = ["+experiment=posture", "scale=small", "task=hopper", "reward=ea", "es.seed=0", "es.pop_size=20",
          "task.hidden=8", f"es.max_steps={PRESET_STEPS}", "parallel.workers=1", "log.console=true", "log.tensorboard=false"]
RUNS = ["hopper_ea_init0.1_seed0", "hopper_ea_init0.03_seed0"]
SLURM = ["hydra/launcher=submitit_slurm", "hydra.launcher.cpus_per_task=1", "hydra.launcher.timeout_min=10"]


def _absent(what):
    """No cluster: a skip, except under MJVAR_CLUSTER_TESTS=1, where .ci/run starts both
    clusters and a missing one is a failure."""
    if os.environ.get("MJVAR_CLUSTER_TESTS") == "1":
        pytest.fail(f"MJVAR_CLUSTER_TESTS=1 but {what}")
    pytest.skip(what)


def _env(**extra):
    env = dict(os.environ, MUJOCO_GL="disable", SLURM_CONF=str(SLURM_CONF),
               RAY_AUTH_TOKEN_PATH=str(RAY_STATE / "auth_token"))
    env.pop("RAY_ADDRESS", None)
    env.update(extra)
    return env


def _train(*args, **popen):
    """The CLI in its own session. Its output goes to pipes unless `stdout`/`stderr` say
    otherwise: a run that nobody reads while it runs needs files (a full pipe blocks it)."""
    return subprocess.Popen([sys.executable, "-m", "mjvar.train", *args], cwd=popen.pop("cwd", REPO),
                            env=popen.pop("env", _env()), stdout=popen.pop("stdout", subprocess.PIPE),
                            stderr=popen.pop("stderr", subprocess.PIPE), text=True, start_new_session=True, **popen)


def _finish(p, timeout=400):
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, err = p.communicate()
        pytest.fail(f"still running after {timeout} s; stderr: {err[-3000:]}")
    return out, err


def _result(run):
    """Everything a run's results are: each generation's row (less its timings), the best
    controller, the ES state of the final checkpoint."""
    rows = [json.loads(x) for x in (run / "progress.jsonl").read_text().splitlines()]
    for r in rows:
        r.pop("wall_s"), r.pop("steps_per_s")
    state = load_checkpoint(run / "checkpoint.pt")
    return rows, load_controller(run / "best.npz").params, state["es"]["center"].numpy(), state["steps"]


def _same_results(a, b):
    ra, rb = _result(a), _result(b)
    assert ra[0] == rb[0]
    np.testing.assert_array_equal(ra[1], rb[1])
    np.testing.assert_array_equal(ra[2], rb[2])
    assert ra[3] == rb[3]


# -- Slurm ----------------------------------------------------------------------------------------
def _slurm(*args, check=True):
    return subprocess.run(list(args), env=_env(), capture_output=True, text=True, timeout=60, check=check)


@pytest.fixture(scope="module")
def slurm():
    if not SLURM_CONF.is_file() or _slurm("sinfo", "-h", "-o", "%T", check=False).returncode != 0:
        _absent("no Slurm cluster: scripts/cluster/slurm.sh start")
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    return SLURM_CONF


def _script(*args):
    subprocess.run(["bash", str(REPO / "scripts" / "cluster" / args[0]), *args[1:]], check=True, timeout=240,
                   capture_output=True)


@pytest.fixture(scope="module")
def preset_reference(tmp_path_factory, slurm):
    """The tiny preset sweep through the local (basic) launcher: the reference."""
    ref = tmp_path_factory.mktemp("local") / "sweep"
    out, err = _finish(_train("-m", *PRESET, f"hydra.sweep.dir={ref}"))
    assert sorted(d.name for d in ref.iterdir() if d.is_dir()) == sorted(RUNS), err[-2000:]
    return ref


def test_a_preset_through_submitit_slurm_ends_as_through_the_local_launcher(tmp_path, preset_reference):
    sweep = tmp_path / "slurm"
    p = _train("-m", *PRESET, *SLURM, f"hydra.sweep.dir={sweep}")
    out, err = _finish(p)
    assert p.returncode == 0, err[-3000:]
    jobs = [j.name for j in (sweep / ".submitit").iterdir() if re.fullmatch(r"\d+_\d+", j.name)]
    assert len(jobs) == 2                   # it did go through Slurm: one array job, two tasks
    for run in RUNS:
        _same_results(preset_reference / run, sweep / run)


def _wait_for(cond, timeout, what, proc=None):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if cond():
            return
        if proc is not None and proc.poll() is not None:
            pytest.fail(f"the driver ended before {what}: {proc.stderr.read()[-3000:]}")
        time.sleep(0.2)
    pytest.fail(f"no {what} in {timeout} s")


def _job_of(sweep, num):
    """The Slurm id of job `num` of the sweep (array task `num`: the folder submitit names by it)."""
    ids = [d.name for d in (sweep / ".submitit").iterdir() if re.fullmatch(rf"\d+_{num}", d.name)]
    if not ids and num == 0:     # a sweep of one job is submitted as a plain job, not an array
        ids = [d.name for d in (sweep / ".submitit").iterdir() if re.fullmatch(r"\d+", d.name)]
    return ids[0] if len(ids) == 1 else None


def _rows(run):
    f = run / "progress.jsonl"
    return len(f.read_text().splitlines()) if f.is_file() else 0


def test_a_cancelled_job_is_one_line_and_the_same_command_resumes_it(tmp_path, preset_reference):
    """One job after the other (array_parallelism=1); the second is cancelled after two
    generations. checkpoint_every=1000: the only checkpoint it has is the one its cancel
    (SIGTERM, then SIGKILL KillWait=5 s later) made it write."""
    sweep = tmp_path / "slurm"
    command = ["-m", *PRESET, "log.checkpoint_every=1000", *SLURM, "hydra.launcher.array_parallelism=1",
               f"hydra.sweep.dir={sweep}"]
    p = _train(*command)
    second = sweep / RUNS[1] / "checkpoint.pt"
    _wait_for(lambda: _rows(sweep / RUNS[1]) >= 2, 300, "two generations of the second run", p)
    job = _job_of(sweep, 1)
    assert job is not None
    _slurm("scancel", job)
    t0 = time.time()
    out, err = _finish(p, timeout=120)
    assert p.returncode == 1
    lines = [x for x in err.splitlines() if x.startswith("mjvar.train:")]
    assert len(lines) == 1, err[-3000:]
    assert re.fullmatch(rf"mjvar\.train: run {re.escape(str(sweep / RUNS[1]))} \(Slurm job {job}\) ended "
                        rf"CANCELLED before finishing; its log: \S+; resume the sweep with: "
                        rf"python -m mjvar\.train .*", lines[0]), lines[0]
    assert "Traceback" not in err and "UncompletedJobError" not in err
    assert time.time() - t0 < 60             # noticed at once, not after submitit's minutes
    resume = shlex.split(lines[0].split("resume the sweep with: ", 1)[1])
    assert resume[:3] == ["python", "-m", "mjvar.train"] and resume[3:] == command
    state = load_checkpoint(second)          # written on the cancel's SIGTERM
    assert 2 <= state["generation"] and state["steps"] < PRESET_STEPS, \
        f"the cancel left the run finished (generation {state['generation']}, {state['steps']} steps): its " \
        "remainder did not outlast KillWait"
    finished = {f: f.stat().st_mtime_ns for f in (sweep / RUNS[0]).rglob("*")
                if f.is_file() and ".hydra" not in f.parts and f.suffix != ".log" and f.name != ".mjvar.lock"}

    p = _train(*resume[3:])                  # the very command the line gave
    out, err = _finish(p)
    assert p.returncode == 0, err[-3000:]
    logs = "".join(f.read_text(errors="replace") for f in (sweep / ".submitit").glob("*/*_log.out"))
    assert f"{sweep / RUNS[0]}: already finished" in logs
    assert f"resuming {sweep / RUNS[1]} at generation {state['generation']}" in logs
    assert {f: f.stat().st_mtime_ns for f in finished} == finished       # the finished run untouched
    for run in RUNS:
        _same_results(preset_reference / run, sweep / run)


def test_without_accounting_a_vanished_job_is_still_one_line(tmp_path, slurm):
    _script("slurm.sh", "stop-accounting")
    try:
        assert _slurm("sacct", "-j", "1", check=False).returncode != 0    # accounting is down
        sweep = tmp_path / "s"
        # a budget no cancel can outlast (100 000 steps trained for 6 s, KillWait is 5 s): the
        # run only ever gets its first generations before the cancel's SIGKILL
        p = _train("-m", "es.pop_size=4", "task.hidden=4", "es.max_steps=2000000", "log.console=true",
                   "parallel.workers=1", *SLURM, f"hydra.sweep.dir={sweep}")
        _wait_for(lambda: any(sweep.glob("*/progress.jsonl")), 300, "progress of the run", p)
        job = _job_of(sweep, 0)
        _slurm("scancel", job)
        out, err = _finish(p, timeout=180)
        assert p.returncode == 1
        lines = [x for x in err.splitlines() if x.startswith("mjvar.train:")]
        assert len(lines) == 1 and f"(Slurm job {job}) ended CANCELLED before finishing" in lines[0], err[-3000:]
        assert f"hydra.sweep.dir={sweep}" in lines[0]
    finally:
        _script("slurm.sh", "start-accounting")


TIMED = ["es.pop_size=20", "task.hidden=8", "log.checkpoint_every=1000", "parallel.workers=1", "log.console=true",
         "log.tensorboard=false", "es.seed=3"]


# A probe's steps/s underestimates a longer run's: its episodes are the first generations'
# short falls (about 16 steps), and an evolving Hopper's episodes grow (to about 640 steps by
# 1.1 M steps), so fewer resets per step. Measured: 10.2k steps/s in the probe against 14.3k
# over a 1.1 M-step run beside other work; on a quiet CI machine a run sized for 110 s from the
# probe computed for about 60 s (1.8x). The budget is therefore sized for RATE_GROWTH times the
# probe's rate: at least `seconds` of compute, up to twice that if the rate does not grow.
RATE_GROWTH = 2.0


def _budget_for(seconds, tmp_path):
    """es.max_steps=N such that the TIMED run computes for at least about `seconds` on this
    machine now (from a short probe run's own wall time per step, times RATE_GROWTH)."""
    probe = tmp_path / "probe"
    p = _train(*TIMED, "es.max_steps=8000", f"hydra.run.dir={probe}")
    _finish(p)
    assert p.returncode == 0
    rows = [json.loads(x) for x in (probe / "progress.jsonl").read_text().splitlines()]
    rate = rows[-1]["steps"] / rows[-1]["wall_s"]
    return max(40_000, int(RATE_GROWTH * rate * seconds / 1000) * 1000)


def test_a_time_limit_shorter_than_the_run_requeues_it_and_it_ends_as_an_uninterrupted_run(tmp_path, slurm):
    """timeout_min=2, the warning (USR2) 30 s before it: Slurm sends it 60 to 90 s into a job
    (it may be up to ~30 s early; a 1-minute limit would warn a requeued job as it starts).
    The run computes for 110 to 220 s (_budget_for), so it needs a second job or more;
    checkpoint_every=1000 writes no checkpoint before the end, so the requeued job can only
    resume from the one written on the warning."""
    budget = f"es.max_steps={_budget_for(110, tmp_path)}"
    timed = [*TIMED, budget]
    ref = tmp_path / "local"
    # beside the Slurm job (2 cores), its output to a file: unread, a pipe filled up with its
    # console lines and held it back until the Slurm job had ended (CI: 416 s for this test)
    with open(tmp_path / "local.log", "w") as ref_log:       # the child keeps its own descriptor
        p_ref = _train("-m", *timed, f"hydra.sweep.dir={ref}", stdout=ref_log, stderr=subprocess.STDOUT)
    sweep = tmp_path / "slurm"
    p = _train("-m", *timed, "hydra/launcher=submitit_slurm", "hydra.launcher.cpus_per_task=1",
               "hydra.launcher.timeout_min=2", "hydra.launcher.signal_delay_s=30",
               "hydra.launcher.max_num_timeout=10", f"hydra.sweep.dir={sweep}")
    out, err = _finish(p, timeout=580)
    assert p.returncode == 0, err[-3000:]
    _finish(p_ref, timeout=580)
    assert p_ref.returncode == 0, (tmp_path / "local.log").read_text()[-3000:]
    job = _job_of(sweep, 0)
    log = (sweep / ".submitit" / job / f"{job}_0_log.out").read_text(errors="replace")
    assert "SIGUSR2 received: checkpoint written" in log
    assert "Requeued job" in log
    assert re.search(r"resuming \S+ at generation [1-9]", log)        # the requeued job went on from it
    _same_results(ref / "0_hopper_ea", sweep / "0_hopper_ea")


# -- Ray ------------------------------------------------------------------------------------------
def _ray_address():
    f = RAY_STATE / "address"
    return f.read_text().strip() if f.is_file() else None


def _ray_query(expr, address):
    """The value of the Python expression `expr` (JSON) in a driver joined to the cluster at `address`.
    The answer goes through a file: Ray writes lines of its own to stdout (CI once read one of them as
    the answer)."""
    with tempfile.TemporaryDirectory() as d:
        answer = pathlib.Path(d) / "answer.json"
        code = ("import json, pathlib, sys, ray;"
                "ray.init(address=sys.argv[1], log_to_driver=False, logging_level='ERROR');"
                "from ray._private.state import state;"
                f"pathlib.Path(sys.argv[2]).write_text(json.dumps({expr}))")
        out = subprocess.run([sys.executable, "-c", code, address, str(answer)], env=_env(), capture_output=True,
                             text=True, timeout=120)
        assert out.returncode == 0 and answer.is_file(), \
            f"the Ray query failed (exit {out.returncode}):\n{out.stdout[-2000:]}\n{out.stderr[-2000:]}"
        return json.loads(answer.read_text())


def _ray_nodes():
    """The indices of the cluster's alive nodes (its nodes carry the resource mjvar_node_I)."""
    nodes = _ray_query("[[k for k in n['Resources'] if k.startswith('mjvar_node_')] for n in ray.nodes()"
                       " if n['Alive']]", _ray_address())
    return sorted(int(k[0].rsplit("_", 1)[1]) for k in nodes if k)


@pytest.fixture
def ray_cluster():
    pytest.importorskip("ray")
    if _ray_address() is None:
        _absent("no Ray cluster: scripts/cluster/ray.sh start 3")
    n = int((RAY_STATE / "nodes").read_text())
    _script("ray.sh", "start", str(n))        # brings back nodes an earlier test killed
    assert _ray_nodes() == list(range(n))
    return _ray_address()


RAY_RUN = ["es.pop_size=12", "task.hidden=8", "es.max_steps=40000", "log.checkpoint_every=1", "es.seed=1",
           "log.console=true", "log.tensorboard=false"]
# a run that outlasts a lost node: a kill waits until Ray counts the node dead (~17 s) and a
# replacement's process must start after it; RAY_RUN trains for 2-3 s, which can end before
# the kill lands (CI once had no loss to report), RAY_LONG for about 20 s
RAY_LONG = [a if not a.startswith("es.max_steps=") else "es.max_steps=400000" for a in RAY_RUN]


def _reference(factory, run):
    ref = factory.mktemp("ray_ref") / "local"
    p = _train(*run, "parallel.workers=2", f"hydra.run.dir={ref}")
    _finish(p)
    assert p.returncode == 0
    return ref


@pytest.fixture(scope="module")
def ray_reference(tmp_path_factory):
    return _reference(tmp_path_factory, RAY_RUN)


@pytest.fixture(scope="module")
def ray_reference_long(tmp_path_factory):
    return _reference(tmp_path_factory, RAY_LONG)


def _actor_nodes(n_nodes):
    """{node index: PIDs of its mjvar evaluation actors}: an actor is a child of its node's raylet."""
    procs = {}
    for d in pathlib.Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text().rsplit(")", 1)[1].split()
                procs[int(d.name)] = (int(stat[1]), int(stat[2]), (d / "cmdline").read_bytes())
            except (OSError, IndexError, ValueError):
                pass
    out = {}
    for i in range(n_nodes):
        pid_file = RAY_STATE / f"node{i}" / "pid"
        if not pid_file.is_file():
            continue
        pgid = int(pid_file.read_text())
        raylets = {pid for pid, (ppid, pg, cmd) in procs.items() if pg == pgid and b"raylet/raylet" in cmd}
        out[i] = [pid for pid, (ppid, pg, cmd) in procs.items() if ppid in raylets and cmd.startswith(b"ray::_EvalActor")]
    return out


def test_ray_on_three_nodes_ends_as_the_local_backend(tmp_path, ray_cluster, ray_reference):
    p = _train(*RAY_RUN, "parallel.backend=ray", f"parallel.address={ray_cluster}", "parallel.ray_tasks=3",
               f"hydra.run.dir={tmp_path / 'ray'}")
    out, err = _finish(p)
    assert p.returncode == 0, err[-3000:]
    _same_results(ray_reference, tmp_path / "ray")


@pytest.mark.parametrize("actors,spare", [(2, True), (3, False)])
def test_a_lost_ray_node_costs_nothing_with_or_without_a_spare_cpu(tmp_path, ray_cluster, ray_reference_long,
                                                                   actors, spare):
    # RAY_LONG either way: with a spare CPU the run must last until the replacement has
    # started; without one, RAY_RUN's few seconds of training once ended before the kill
    # (CI: no loss to report)
    run = tmp_path / "ray"
    p = _train(*RAY_LONG, "parallel.backend=ray", f"parallel.address={ray_cluster}",
               f"parallel.ray_tasks={actors}", f"hydra.run.dir={run}")
    _wait_for(lambda: _rows(run) >= 3, 300, "three generations of the Ray run", p)
    hosts = _actor_nodes(3)
    victim = next(i for i in (1, 2) if hosts.get(i))      # a worker node with an actor (never the head)
    before = _rows(run)
    _script("ray.sh", "kill", str(victim))
    out, err = _finish(p)
    assert p.returncode == 0, err[-3000:]
    assert "Ray lost an evaluation actor (1 in this run)" in err, \
        f"the run had {_rows(run) - before} generations left when node {victim} was killed; {err[-3000:]}"
    assert ("a replacement Ray actor joined" in err) == spare, err[-3000:]
    _same_results(ray_reference_long, run)


def test_address_null_never_joins_a_running_cluster(tmp_path, ray_cluster):
    """Even with RAY_ADDRESS naming the cluster (Ray's own discovery would join it), a run with
    parallel.address=null starts a private local Ray: the cluster never sees its driver."""
    p = _train("es.pop_size=4", "task.hidden=4", "es.max_steps=600", "log.console=false", "parallel.backend=ray",
               f"hydra.run.dir={tmp_path / 'r'}", env=_env(RAY_ADDRESS=ray_cluster))
    out, err = _finish(p)
    assert p.returncode == 0, err[-3000:]
    assert p.pid not in _ray_query("[j['DriverPid'] for j in state.job_table()]", ray_cluster)
