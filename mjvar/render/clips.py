"""Clips of the best controller in the training's TensorBoard (`log.video_every`).

The trainer's process never loads OpenGL (its backend would be fixed at the first
dm_control import, long before the configuration is read, and `python -m mjvar.train`
turns it off). A clip is rendered instead by one worker process per run, started before
any compute. The worker renders a first frame of the robot to prove it can: with EGL, and
if that fails with OSMesa (software): the candidates of `mjvar.render.camera.gl_candidates`, as
`select_gl_backend` tries them, but by starting a second worker rather than probing first,
since a worker is disposable; a MUJOCO_GL naming another backend is used alone (`disable`
is the trainer saying that it does not render itself, not a choice for the worker). The
worker's camera is `mjvar.render.camera.TrackCamera`, its episode `mjvar.evaluation.rollout.rollout`,
its TensorBoard record `mjvar.render.video.add_gif`. Then it turns each request into an
animated GIF under the tag `videos/best` in the run's `tb/` (its own event file,
`*.videos`). Requests carry a copy of `best.npz`, so the
training may write a new best while a clip renders; the worker runs at lower priority
beside the training, and one request at a time is in flight (a new one waits for the
last). Nothing flows back into the training: its results do not depend on the clips.

The clip: one episode of episode seed 0 under the run's own variations, at most 1000
control steps, `WIDTH` x `HEIGHT` pixels, a frame every `EVERY` control steps (the reset
frame first), played in real time; floor reflections off (they double llvmpipe's cost
per frame), otherwise what `mjvar.render` shows from the same camera.
"""
from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import queue
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from typing import Optional

TAG = "videos/best"
WIDTH, HEIGHT = 160, 120      # a TensorBoard thumbnail; the per-frame cost barely depends on it
EVERY = 5                     # 12.1 frames/s of simulated time, 201 frames for 1000 steps
EPISODE_SEED = 0              # the same episode every time: clips compare across generations
TB_SUFFIX = ".videos"
NICE = 10                     # the worker yields the cores to the training's evaluation
START_TIMEOUT_S = 180.0
_PREFIX = "mjvar-video: "     # protocol lines on the worker's stdout (anything else is ignored)


class VideoUnavailable(RuntimeError):
    """The worker could not start or render a first frame: raised before any compute."""


class VideoRecorder:
    """The parent's side: start the worker (`start`), ask for clips (`submit`), `close`."""

    TAG = TAG

    def __init__(self, tb_dir, task: str, reward: str, noise, *, width: int = WIDTH,
                 height: int = HEIGHT, every: int = EVERY, warn=None, weights=None):
        self.tb_dir = pathlib.Path(tb_dir)
        self.config = dict(tb_dir=str(self.tb_dir), task=task, reward=reward,
                           noise=noise.to_dict(), width=width, height=height, every=every,
                           weights=dataclasses.asdict(weights) if weights is not None else {})
        self._warn = warn or (lambda msg: print(msg, file=sys.stderr, flush=True))
        self._proc: Optional[subprocess.Popen] = None
        self._lines: "queue.Queue[Optional[str]]" = queue.Queue()
        self._pending: Optional[int] = None
        self._tmp: Optional[pathlib.Path] = None
        self.backend: Optional[str] = None
        self.clips = 0
        self.failed: Optional[str] = None
        self.render_seconds = 0.0
        self._backends = []
        self._launch_error: Optional[str] = None

    # -- the worker process ------------------------------------------------------------------
    def start(self) -> "VideoRecorder":
        """Start the worker and wait until it has rendered a first frame (`launch`, then
        `wait_ready`)."""
        return self.launch().wait_ready()

    def launch(self) -> "VideoRecorder":
        """Start the worker with the first backend; the caller may work until `wait_ready`
        (the worker's imports and first frame take a second or two)."""
        from mjvar.render.camera import gl_candidates
        requested = os.environ.get("MUJOCO_GL", "").strip().lower()
        self._backends = gl_candidates("" if requested == "disable" else requested)
        self._tmp = pathlib.Path(tempfile.mkdtemp(prefix="mjvar-video-"))
        self._launch(self._backends[0])
        return self

    def wait_ready(self) -> "VideoRecorder":
        """Wait for the worker's first frame, trying the next backend if it fails;
        VideoUnavailable (naming every backend tried and why it failed) when none renders."""
        failures = []
        for i, backend in enumerate(self._backends):
            if i:
                self._launch(backend)
            why = self._ready()
            if why is None:
                self.backend = backend
                if failures:
                    self._warn(f"mjvar.train: clips: {'; '.join(failures)}; using MUJOCO_GL={backend}"
                               + (" (software rendering)" if backend == "osmesa" else ""))
                return self
            failures.append(f"MUJOCO_GL={backend}: {why}")
        self._cleanup()
        raise VideoUnavailable("no OpenGL backend renders here (" + "; ".join(failures) + ")")

    def _launch(self, backend: str) -> None:
        from mjvar.render.camera import gl_env
        env = gl_env(backend)
        env.setdefault("LP_NUM_THREADS", "1")   # llvmpipe: one thread, the cores are the training's
        root = str(pathlib.Path(__file__).resolve().parents[2])   # this mjvar, not another install
        env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
        self._lines = queue.Queue()
        try:
            self._proc = subprocess.Popen([sys.executable, "-m", "mjvar.render.clips", json.dumps(self.config)],
                                          stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env,
                                          text=True, bufsize=1)
        except OSError as e:
            self._proc, self._launch_error = None, f"cannot start a process ({e})"
            return
        self._launch_error = None
        threading.Thread(target=self._read, args=(self._proc, self._lines), daemon=True).start()

    def _ready(self) -> Optional[str]:
        if self._launch_error is not None:
            return self._launch_error
        kind, rest = self._reply(START_TIMEOUT_S)
        if kind == "ready":
            return None
        self._stop(cleanup=False)
        return rest

    @staticmethod
    def _read(proc, lines):
        for line in proc.stdout:
            if line.startswith(_PREFIX):
                lines.put(line[len(_PREFIX):].rstrip("\n"))
        lines.put(None)

    def _reply(self, timeout: Optional[float]):
        try:
            line = self._lines.get(timeout=timeout)
        except queue.Empty:
            return "error", f"no answer from the video worker within {timeout:.0f} s"
        if line is None:
            code = self._proc.wait()
            return "error", f"the video worker exited with status {code}"
        kind, _, rest = line.partition(" ")
        return kind, rest

    def _wait_pending(self) -> None:
        if self._pending is None:
            return
        step, self._pending = self._pending, None
        kind, rest = self._reply(None)
        if kind == "done":
            self.clips += 1
            self.render_seconds += float(rest.split()[-1])
        else:
            self.failed = rest
            self._warn(f"mjvar.train: the clip of step {step} failed ({rest}); no more clips in this run")
            self._stop()

    def submit(self, controller_path, step: int, progress: float = 0.0) -> bool:
        """Ask for a clip of the controller file at global step `step`; False when the
        worker has failed (said once, on stderr) or there is no controller yet."""
        self._wait_pending()
        path = pathlib.Path(controller_path)
        if self._proc is None or self.failed or not path.is_file():
            return False
        copy = self._tmp / f"best_{step}.npz"
        shutil.copyfile(path, copy)
        job = dict(controller=str(copy), step=int(step), progress=float(progress))
        try:
            self._proc.stdin.write(json.dumps(job) + "\n")
            self._proc.stdin.flush()
        except (BrokenPipeError, OSError) as e:
            self.failed = f"the video worker is gone ({e})"
            self._warn(f"mjvar.train: {self.failed}; no more clips in this run")
            self._stop()
            return False
        self._pending = int(step)
        return True

    def close(self) -> None:
        """Wait for the clip in flight, then end the worker."""
        try:
            self._wait_pending()
        finally:
            self._stop()

    def _stop(self, cleanup: bool = True):
        proc, self._proc = self._proc, None
        if proc is not None:
            try:
                proc.stdin.close()
            except OSError:
                pass
            try:
                proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        if cleanup:
            self._cleanup()

    def _cleanup(self):
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None


# ---- the worker ------------------------------------------------------------------------------

def _say(kind: str, text: str = "") -> None:
    print(f"{_PREFIX}{kind} {' '.join(str(text).split())}", flush=True)


class _Clips:
    """One environment and camera for the whole run; each clip is one episode."""

    def __init__(self, cfg: dict):
        from mjvar.render.camera import RenderBackendError, TrackCamera
        from mjvar.tasks import load
        from mjvar.variations import NoiseConfig
        self.cfg = cfg
        w = cfg.get("weights", {})
        self.env = load(cfg["task"], reward=cfg["reward"], noise=NoiseConfig.from_dict(cfg["noise"]),
                        reward_alive=w.get("alive"), reward_stall=w.get("stall"))
        self.env.task.next_episode_seed = EPISODE_SEED
        self.env.reset()
        self.camera = TrackCamera(self.env.physics, cfg["width"], cfg["height"], shadows=False,
                                  reflections=False)
        if not self.camera.render().any():
            raise RenderBackendError("it rendered a blank frame")
        # tensorboard's own event writer (what torch's SummaryWriter wraps): no torch import here
        from tensorboard.summary.writer.event_file_writer import EventFileWriter
        self.writer = EventFileWriter(cfg["tb_dir"], filename_suffix=TB_SUFFIX)

    def clip(self, job: dict) -> tuple:
        from mjvar.store.checkpoint import load_controller
        from mjvar.evaluation.rollout import rollout
        from mjvar.tasks.robots import CONTROL_DT
        from mjvar.render.video import GifEncoder, add_gif
        t0 = time.perf_counter()
        controller = load_controller(job["controller"])
        cfg, env = self.cfg, self.env
        env.task.progress = job["progress"]
        gif = GifEncoder(fast=True)

        def shoot(step, ts):
            if step % cfg["every"] == 0:
                gif.append(self.camera.render())
        # a diverged episode ends there, as in the evaluator
        length = rollout(env, controller, shoot, seed=EPISODE_SEED, stop_on_divergence=True).length
        frames = length // cfg["every"] + 1
        add_gif(self.writer, TAG, gif.to_bytes(1.0 / (CONTROL_DT * cfg["every"])), cfg["width"],
                cfg["height"], job["step"])
        self.writer.flush()
        pathlib.Path(job["controller"]).unlink(missing_ok=True)
        return frames, length, time.perf_counter() - t0

    def close(self):
        self.writer.close()
        self.env.physics.free()


def worker(config_json: str) -> int:
    try:
        clips = _Clips(json.loads(config_json))
    except Exception as e:
        _say("error", f"{type(e).__name__}: {e}")
        # at once: a half-made GL context's destructor would print a traceback at exit
        os._exit(1)
    _say("ready", os.environ.get("MUJOCO_GL", ""))
    try:   # started at full priority, so the run waits for it as little as possible
        os.nice(NICE)
    except OSError:
        pass
    try:
        for line in sys.stdin:
            if not line.strip():
                continue
            try:
                frames, length, seconds = clips.clip(json.loads(line))
            except Exception as e:
                _say("error", f"{type(e).__name__}: {e}")
                return 1
            _say("done", f"{frames} {length} {seconds:.3f}")
    finally:
        clips.close()
    return 0


if __name__ == "__main__":
    sys.exit(worker(sys.argv[1]))
