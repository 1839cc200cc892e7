"""What `python -m mjvar.train -m` does for a sweep that outlives one sitting, or one job.

- **Where a sweep lives and how to resume it.** At the start of every multirun the
  driver prints one line: the sweep's directory and the exact command that continues it
  (the same command, with `hydra.sweep.dir=` fixed where the directory has a timestamp).
  Re-running that command skips the finished runs and resumes the others from their
  checkpoints (mjvar.train's resume).
- **Slurm jobs that end without a result** (`hydra/launcher=submitit_slurm`): cancelled,
  failed, timed out for good, or gone from the queue on a cluster without accounting.
  The driver watches its jobs itself (`squeue`, which needs no accounting, then `sacct`),
  waits for all of them, and ends with one line per such job naming its run directory,
  its state and the command that resumes the sweep, and exit status 1: never submitit's
  traceback, never a wait for a job that no longer exists.
- **A time limit or a cancel inside a job** (:class:`CheckpointOnSignal`): in a Slurm job,
  SIGTERM (a cancel, a preemption, the time limit) and submitit's warning signal (USR2,
  `hydra.launcher.signal_delay_s` before the limit) make the trainer finish its
  generation and write a checkpoint before the signal takes its course: submitit's
  handler then requeues the job (`hydra.launcher.max_num_timeout` times), and the
  requeued job resumes from that checkpoint.
"""
from __future__ import annotations

import os
import pathlib
import shlex
import signal
import subprocess
import sys
import threading
import time
from typing import Callable, Dict, List, Optional

try:
    from hydra.experimental.callback import Callback
except ImportError:  # pragma: no cover - Hydra is a dependency
    Callback = object

PROGRAM = "python -m mjvar.train"
# Slurm states of a job that may still produce its result
ACTIVE_STATES = {"PENDING", "RUNNING", "REQUEUED", "REQUEUE_HOLD", "REQUEUE_FED", "COMPLETING", "CONFIGURING",
                 "SUSPENDED", "RESIZING", "SIGNALING", "STAGE_OUT", "PREEMPTED", "RESV_DEL_HOLD", "STOPPED",
                 "READY", "UNKNOWN"}


# -- the sweep's directory and its resume command ---------------------------------------------------
def resume_command(sweep_dir: str, argv: Optional[List[str]] = None, fixed: bool = False) -> str:
    """The command line that continues this sweep: the driver's own arguments, with
    `hydra.sweep.dir=` added when the directory is not fixed by them or by a preset."""
    args = list(sys.argv[1:] if argv is None else argv)
    if not fixed and not any(a.startswith("hydra.sweep.dir=") for a in args):
        args.append(f"hydra.sweep.dir={sweep_dir}")
    return " ".join([PROGRAM, shlex.join(args)]) if args else PROGRAM


class SweepCallback(Callback):
    """Hydra callback (conf/config.yaml, hydra.callbacks): the resume line at the start of
    every multirun; the watch over submitit's Slurm jobs."""

    def on_multirun_start(self, config, **kwargs) -> None:
        from omegaconf import OmegaConf
        raw = OmegaConf.to_container(config.hydra.sweep, resolve=False)["dir"]
        sweep_dir = str(config.hydra.sweep.dir)      # resolved once: the launcher reuses it
        command = resume_command(sweep_dir, fixed="${now:" not in str(raw))
        print(f"mjvar.train: sweep directory {sweep_dir}; to resume it (finished runs are skipped): {command}",
              flush=True)
        watch_submitit_jobs(command)


# -- the driver's watch over Slurm jobs ------------------------------------------------------------
POLL_S = 5.0          # between two looks at the queue
GONE_POLLS = 3        # looks at a job neither squeue nor sacct knows, before it counts as gone
RESULT_GRACE_S = 10.0  # a finished job's result file may reach a shared file system late


class _Queue:
    """One `squeue` call for all of a sweep's jobs per POLL_S (it needs no accounting)."""

    def __init__(self):
        self.ids: set = set()
        self.states: Dict[str, str] = {}
        self.stamp = -float("inf")

    def state(self, job_id: str) -> Optional[str]:
        if time.monotonic() - self.stamp >= POLL_S:
            self.refresh()
        return self.states.get(job_id)

    def refresh(self) -> None:
        self.stamp = time.monotonic()
        mains = sorted({j.split("_")[0] for j in self.ids})
        try:
            out = subprocess.run(["squeue", "-h", "-r", "-t", "all", "-j", ",".join(mains), "-o", "%i|%T"],
                                 capture_output=True, text=True, timeout=60)
        except (OSError, subprocess.TimeoutExpired):
            self.states = {}
            return
        states = {}
        for line in out.stdout.splitlines():
            jid, _, st = line.strip().partition("|")
            if jid:
                states[jid] = st.split()[0] if st else "UNKNOWN"
        self.states = states


class _WatchedJob:
    """A submitit job as the launcher sees it, whose results() never raises for a job that
    ended without a result and never waits for one that left the queue."""

    def __init__(self, job, queue: _Queue, describe: Callable[[], str]):
        self._job, self._queue, self._describe = job, queue, describe
        self.failure: Optional[str] = None
        queue.ids.add(job.job_id)

    def __getattr__(self, name):
        return getattr(self._job, name)

    def _final_state(self) -> Optional[str]:
        """The job's state once it has ended without a result file; None while it may still
        produce one."""
        job, gone = self._job, 0
        while not job.paths.result_pickle.exists():
            state = self._queue.state(job.job_id)
            if state is None:       # not in slurmctld's memory: ask the accounting, if any
                state = job.watcher.get_state(job.job_id, mode="force")
            if state.upper() == "UNKNOWN" and self._queue.states.get(job.job_id) is None:
                gone += 1
                if gone >= GONE_POLLS:
                    return "gone from the queue (no accounting to tell why)"
            elif state.upper() not in ACTIVE_STATES:
                deadline = time.monotonic() + RESULT_GRACE_S
                while time.monotonic() < deadline and not job.paths.result_pickle.exists():
                    time.sleep(0.5)
                return None if job.paths.result_pickle.exists() else state
            else:
                gone = 0
            time.sleep(POLL_S)
        return None

    def results(self):
        import submitit
        state = self._final_state()
        if state is None:
            try:
                return self._job.results()
            except (submitit.core.utils.UncompletedJobError, submitit.core.utils.FailedJobError) as e:
                lines = [x.strip() for x in str(e).splitlines() if x.strip() and not x.startswith("-")]
                state = "FAILED" + (f" ({lines[-1][:200]})" if lines else "")
        elif state.startswith("FAILED") or state.startswith("OUT_OF_MEMORY"):
            last = _last_line(self._job.paths.stderr)
            if last:
                state += f" ({last[:200]})"
        self.failure = (f"run {self._describe()} (Slurm job {self._job.job_id}) ended {state} before finishing; "
                        f"its log: {self._job.paths.stderr}")
        return [None]


def _last_line(path: pathlib.Path) -> str:
    try:
        lines = [x for x in path.read_text(errors="replace").splitlines() if x.strip()]
    except OSError:
        return ""
    return lines[-1].strip() if lines else ""


def _run_dir(launcher, overrides, num: int) -> str:
    """The run directory of job `num` (hydra.sweep.dir/subdir), as the job itself names it."""
    try:
        from omegaconf import open_dict
        cfg = launcher.hydra_context.config_loader.load_sweep_config(launcher.config, list(overrides))
        with open_dict(cfg.hydra.job):
            cfg.hydra.job.num = num
        return str(pathlib.Path(str(cfg.hydra.sweep.dir)) / str(cfg.hydra.sweep.subdir))
    except Exception:   # noqa: BLE001 - a name for the message only: fall back on the overrides
        return f"#{num} ({' '.join(overrides)})"


_WATCH_LOCK = threading.Lock()


def watch_submitit_jobs(command: str) -> None:
    """Make hydra-submitit-launcher's launchers wait for their jobs through _WatchedJob and
    end the driver with one line per job that ended without a result (exit status 1)."""
    try:
        from hydra_plugins.hydra_submitit_launcher import submitit_launcher as plugin
    except ImportError:
        return
    with _WATCH_LOCK:
        base = plugin.BaseSubmititLauncher
        original = getattr(base.launch, "_mjvar_original", base.launch)

        def launch(self, job_overrides, initial_job_idx):
            if getattr(self, "_EXECUTOR", None) != "slurm":   # submitit_local: no queue to watch
                return original(self, job_overrides, initial_job_idx)
            import submitit
            watched: List[_WatchedJob] = []
            queue = _Queue()
            cls = submitit.AutoExecutor
            had = "map_array" in cls.__dict__
            real = cls.map_array

            def map_array(executor, fn, *iterables):
                jobs = real(executor, fn, *iterables)
                for i, job in enumerate(jobs):
                    num, ov = initial_job_idx + i, list(job_overrides[i])
                    watched.append(_WatchedJob(job, queue, lambda s=self, o=ov, n=num: _run_dir(s, o, n)))
                return watched

            cls.map_array = map_array
            try:
                results = original(self, job_overrides, initial_job_idx)
            finally:
                if had:
                    cls.map_array = real
                else:
                    del cls.map_array
            failed = [w.failure for w in watched if w.failure]
            for line in failed:
                print(f"mjvar.train: {line}; resume the sweep with: {command}", file=sys.stderr, flush=True)
            if failed:
                raise SystemExit(1)
            return results

        launch._mjvar_original = original
        base.launch = launch


# -- inside a job: a checkpoint before a signal takes its course --------------------------------------
def _warning_signals() -> List[int]:
    """SIGTERM and submitit's time-limit/preemption signal (USR2 unless
    SUBMITIT_PREEMPT_SIGNAL names another)."""
    name = os.environ.get("SUBMITIT_PREEMPT_SIGNAL", "USR2")
    sigs = [signal.SIGTERM]
    extra = getattr(signal, name if name.startswith("SIG") else f"SIG{name}", None)
    if extra is not None and extra not in sigs:
        sigs.append(extra)
    return sigs


class CheckpointOnSignal:
    """In a Slurm job (SLURM_JOB_ID set), the warning signals only take note while the
    trainer is inside a generation; after it, :meth:`deliver` lets the trainer write its
    checkpoint and then hands each signal to the handler it would have met (submitit's:
    requeue and exit, or ignore SIGTERM; without one: the signal's default action).
    Elsewhere (no Slurm, or not the main thread) it does nothing."""

    def __init__(self):
        self.active = "SLURM_JOB_ID" in os.environ and threading.current_thread() is threading.main_thread()
        self.pending: List[int] = []
        self._previous: Dict[int, object] = {}

    def __enter__(self):
        if self.active:
            for sig in _warning_signals():
                self._previous[sig] = signal.getsignal(sig)
                signal.signal(sig, self._note)
        return self

    def _note(self, signum, frame):
        if signum not in self.pending:
            self.pending.append(signum)

    def take(self) -> List[int]:
        """The signals noted so far, no longer pending. The trainer takes them, writes its
        checkpoint when there are any, then hands exactly these on (:meth:`deliver`): a
        signal that arrives after the take waits for the next checkpoint, so "checkpoint
        written" is never said of one that was not."""
        taken, self.pending = self.pending, []
        return taken

    def deliver(self, signals: List[int]) -> None:
        """Hand the taken signals on (call it after writing the checkpoint)."""
        for sig in signals:
            previous = self._previous.get(sig, signal.SIG_DFL)
            print(f"mjvar.train: {signal.Signals(sig).name} received: checkpoint written", flush=True)
            if callable(previous):
                previous(sig, None)          # submitit's: may requeue the job and exit
            elif previous == signal.SIG_DFL:
                self._restore()
                os.kill(os.getpid(), sig)    # its default action: the process ends here
                signal.signal(sig, self._note)   # if it did not (a stopped/continued one)

    def _restore(self):
        for sig, previous in self._previous.items():
            signal.signal(sig, previous)

    def __exit__(self, *exc):
        if self.active:
            self._restore()
        return False
