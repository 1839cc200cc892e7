"""Everything mjvar renders goes through here: the choice of OpenGL backend, the robot's
"track" camera and one episode rendered frame by frame. `mjvar.render` (videos),
`mjvar.render.clips` (the training's TensorBoard clips) and `mjvar.gym` (rgb_array frames) all
use :func:`gl_candidates`/:func:`gl_env`, :class:`TrackCamera` and :func:`record_episode`.
Rendering changes only the model's visual settings, never its physics: the near clipping
plane is pulled in (:func:`fit_view`) and shadows are off unless asked for.

OpenGL backend. dm_control fixes its OpenGL platform the first time its rendering module
is imported (``dm_control.mujoco`` imports it, and so does ``mjvar.tasks``), and with
``MUJOCO_GL=egl`` that import itself fails when no EGL display can be initialised, leaving
no way back in the same process. So this module imports nothing of dm_control or
``mjvar.tasks`` at module level. The backends to try are :func:`gl_candidates`: EGL,
then OSMesa (software rendering) when MUJOCO_GL is unset or egl, else the one it names.
:func:`select_gl_backend` decides for this process, trying each candidate but the last by
rendering one frame in a subprocess, and exports the choice (:func:`gl_env`); the
training's clip worker (mjvar.render.clips) tries the same candidates by starting itself with
each. Other modules that want frames call :func:`select_gl_backend` (or
:func:`import_gl`) before they import ``mjvar.tasks``; when dm_control is already loaded
it keeps the backend it has.
"""
from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import time
from typing import Callable, Dict, List, Optional

import numpy as np

from mjvar.settings import check_values, key
from mjvar.variations import EPISODE_STEPS, SEED_HIGH

CAMERA = "track"          # every robot's MJCF has this trackcom camera
MAX_SIDE = 8192           # beyond this, MuJoCo's offscreen buffer is not worth trying
NEAR_CLIP = 0.05          # metres: the farthest the near clipping plane may be from the camera


class RenderBackendError(RuntimeError):
    """No OpenGL backend could render; the CLI prints it and exits with status 1."""


# ---- OpenGL backend ----------------------------------------------------------------------

# Renders one frame of a one-sphere model through dm_control, exactly the path used below,
# so "EGL works" means "this process would render", not merely "libEGL loads".
_PROBE = """
from dm_control import mujoco
physics = mujoco.Physics.from_xml_string(
    "<mujoco><worldbody><light pos='0 0 2'/><geom type='sphere' size='0.1'/></worldbody></mujoco>")
image = physics.render(16, 16)
physics.free()
assert image.shape == (16, 16, 3) and image.any(), "rendered an empty image"
"""

_backend: Optional[str] = None


def gl_candidates(requested: Optional[str] = None) -> List[str]:
    """The OpenGL backends to try, in order, for MUJOCO_GL=`requested` (default: the
    environment's): unset or egl: egl, then osmesa; anything else: that one alone."""
    requested = (os.environ.get("MUJOCO_GL", "") if requested is None else requested).strip().lower()
    return ["egl", "osmesa"] if requested in ("", "egl") else [requested]


def gl_env(backend: str, env=None) -> Dict[str, str]:
    """`env` (default: os.environ) as a process rendering with `backend` needs it:
    MUJOCO_GL, and PyOpenGL's platform to match (dm_control refuses a mismatch)."""
    env = dict(os.environ if env is None else env, MUJOCO_GL=backend)
    if backend in ("egl", "osmesa"):
        env["PYOPENGL_PLATFORM"] = backend
    elif env.get("PYOPENGL_PLATFORM", backend) != backend:
        del env["PYOPENGL_PLATFORM"]
    return env


def probe_gl(backend: str, timeout: float = 120.0) -> Optional[str]:
    """Try to render one frame with MUJOCO_GL=`backend` in a fresh process.

    Returns None when it worked, else a one-line reason (the probe's last error line).
    """
    try:
        proc = subprocess.run([sys.executable, "-c", _PROBE], env=gl_env(backend), capture_output=True,
                              text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return f"rendering one frame took longer than {timeout:.0f} s"
    if proc.returncode == 0:
        return None
    lines = [ln.strip() for ln in proc.stderr.splitlines() if ln.strip()]
    return lines[-1] if lines else f"probe exited with status {proc.returncode}"


def select_gl_backend(verbose: bool = True) -> str:
    """Choose and export the OpenGL backend before dm_control is imported; returns its name.

    The first of :func:`gl_candidates` that renders one frame in a subprocess (the last
    is taken untried), the reason for each failure on stderr. Decided once per process.
    """
    global _backend
    if _backend is not None:
        return _backend
    loaded = sys.modules.get("dm_control._render")
    if loaded is not None:  # too late to choose: use what dm_control already has
        _backend = loaded.BACKEND or "none"
        return _backend
    *tried, last = gl_candidates()
    chosen = last
    for backend in tried:
        why = probe_gl(backend)
        if why is None:
            chosen = backend
            break
        if verbose:
            print(f"mjvar.render: {backend.upper()} failed ({why}); falling back to OSMesa "
                  "(software rendering, MUJOCO_GL=osmesa)", file=sys.stderr, flush=True)
    env = gl_env(chosen)
    os.environ["MUJOCO_GL"] = chosen
    if "PYOPENGL_PLATFORM" in env:
        os.environ["PYOPENGL_PLATFORM"] = env["PYOPENGL_PLATFORM"]
    _backend = chosen
    return _backend


def import_gl():
    """Import dm_control's rendering with the selected backend, or say why it cannot."""
    backend = select_gl_backend()
    try:
        from dm_control import mujoco as dm_mujoco
    except Exception as e:  # the backend's import raises ImportError, RuntimeError, ...
        raise RenderBackendError(f"cannot start OpenGL backend {backend!r} "
                                 f"({type(e).__name__}: {e})") from e
    return dm_mujoco


def cannot_render(e: Exception) -> str:
    """Why the selected backend could not render, in one line."""
    backend = select_gl_backend()
    msg = f"OpenGL backend {backend!r} cannot render ({type(e).__name__}: {e})"
    if backend not in ("egl", "osmesa"):
        msg += ("; dm_control was imported before mjvar.apps.render.select_gl_backend() could pick "
                "a headless backend: set MUJOCO_GL=egl (or osmesa) before importing mjvar.tasks")
    return msg


# ---- the camera ----------------------------------------------------------------------------

def fit_view(model, width: int, height: int) -> None:
    """Make the model's visual settings fit this video (rendering only; physics untouched)."""
    # the GL contexts are made at the first render, sized by the model's offscreen buffer
    buf = model.vis.global_
    buf.offwidth, buf.offheight = max(buf.offwidth, width), max(buf.offheight, height)
    # MuJoCo's near clip is znear * stat.extent, and the 2000 m floor plane makes the extent
    # 400 m, so the near clip (4 m) would lie beyond the track camera (3-4 m from the robot)
    # and hide it; clip at most NEAR_CLIP metres in front of the camera instead.
    extent = float(model.stat.extent)
    if extent > 0 and model.vis.map.znear * extent > NEAR_CLIP:
        model.vis.map.znear = NEAR_CLIP / extent


class TrackCamera:
    """The robot's "track" camera on `physics`, `width` x `height` pixels: the model's view
    fitted (:func:`fit_view`), shadows and floor reflections as asked. `render()` returns
    a frame [H, W, 3] uint8 the caller owns. A backend that cannot render fails where the
    GL contexts are made, at construction or the first frame: RenderBackendError, one line."""

    def __init__(self, physics, width: int, height: int, *, shadows: bool = False,
                 reflections: bool = True):
        from dm_control import mujoco as dm_mujoco
        import mujoco
        fit_view(physics.model, width, height)
        self._first = True
        try:
            # a dm_control suite task's model has no "track" camera: its first camera (free without one)
            model = physics.model.ptr
            camera = CAMERA if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, CAMERA) >= 0 else \
                (0 if model.ncam else -1)
            self._camera = dm_mujoco.Camera(physics, height=height, width=width, camera_id=camera)
            flags = self._camera.scene.flags
            flags[mujoco.mjtRndFlag.mjRND_SHADOW] = bool(shadows)
            if not reflections:
                flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        except Exception as e:
            raise RenderBackendError(cannot_render(e)) from e

    def render(self) -> np.ndarray:
        if not self._first:
            return self._camera.render().copy()   # render() returns a view of a reused buffer
        try:
            image = self._camera.render().copy()
        except Exception as e:
            raise RenderBackendError(cannot_render(e)) from e
        self._first = False
        return image


# ---- episodes ----------------------------------------------------------------------------

@dataclasses.dataclass
class RenderSettings:
    """One rendered episode: its frame size, episode, variations and look (the keys of
    `mjvar.render` but its files; also :func:`record_episode`'s keywords), each key's
    rule stated here once and checked on construction."""
    width: int = key(640, "frame width in pixels", ge=2, le=MAX_SIDE, even=True,
                     why="H.264 in yuv420p, the MP4 every player reads, needs even sides")
    height: int = key(480, "frame height in pixels", ge=2, le=MAX_SIDE, even=True,
                      why="H.264 in yuv420p, the MP4 every player reads, needs even sides")
    every: int = key(1, "keep every N-th control step's frame", ge=1)
    seed: int = key(0, "episode seed", ge=0, le=SEED_HIGH)
    steps: int = key(EPISODE_STEPS, "at most this many control steps", ge=1, le=EPISODE_STEPS)
    init_noise: Optional[float] = key(None, "initial-posture noise (null: the controller's)", ge=0)
    action_noise: Optional[float] = key(None, "action noise (null: the controller's)", ge=0)
    friction: Optional[float] = key(None, "floor-friction amplitude (null: the controller's noise.friction)", ge=0)
    mass: Optional[float] = key(None, "link-mass amplitude (null: the controller's noise.mass)", ge=0)
    strength: Optional[float] = key(None, "motor-strength amplitude (null: the controller's noise.strength)", ge=0)
    length: Optional[float] = key(None, "limb-length amplitude (null: the controller's noise.length)", ge=0)
    shadows: bool = key(False, "draw shadows (false: invisible in these models, and slow on software GL)")

    def __post_init__(self):
        check_values(self)


def noise_overrides(s: RenderSettings) -> Dict[str, float]:
    """The settings' variation levels that replace the controller's (as `load`'s keywords)."""
    return {k: float(getattr(s, f)) for k, f in (("init_noise", "init_noise"), ("action_noise", "action_noise"),
                                                 ("friction", "friction"), ("mass", "mass"),
                                                 ("strength", "strength"), ("length", "length"))
            if getattr(s, f) is not None}


def record_episode(controller, on_frame: Callable[[np.ndarray], None], **settings) -> Dict:
    """Run one episode of `controller`, passing each kept frame ([H, W, 3] uint8, owned by
    the callee) to `on_frame`; returns the episode's info (see :func:`render_episode`,
    whose keywords, :class:`RenderSettings`, these are).

    Streaming keeps memory flat: a 1000-step 640x480 episode is 0.9 GB of frames.
    """
    s = RenderSettings(**settings)
    import_gl()
    from mjvar.evaluation.rollout import rollout

    env = controller.environment(**noise_overrides(s))
    clock = dict(render_s=0.0, frames=0)

    def shoot(step, ts):
        if step % s.every:
            return
        t = time.perf_counter()
        if step == 0:   # the first frame makes the GL contexts: where a backend that cannot render fails
            clock["t0"] = t
            clock["camera"] = TrackCamera(env.physics, s.width, s.height, shadows=s.shadows)
        image = clock["camera"].render()
        clock["render_s"] += time.perf_counter() - t
        if step == 0:
            clock["first_s"] = clock["render_s"]
        on_frame(image)
        clock["frames"] += 1

    try:
        ep = rollout(env, controller, shoot, seed=s.seed, max_steps=s.steps)
        return dict(task=controller.task, episode_seed=env.task.episode_seed,
                    episode_return=ep.reward, length=ep.length, ended=ep.ended, frames=clock["frames"],
                    every=s.every, frame_dt=env.control_timestep() * s.every, width=s.width, height=s.height,
                    backend=select_gl_backend(), render_seconds=clock["render_s"],
                    first_frame_seconds=clock["first_s"], total_seconds=time.perf_counter() - clock["t0"])
    finally:
        env.physics.free()  # GL contexts now, not at exit (OSMesa's atexit free is noisy)


def render_episode(controller, **settings):
    """Frames [T, H, W, 3] uint8 of one episode of `controller`, and its info dict.

    Keywords (:class:`RenderSettings`): width, height; seed: the episode seed (all of the
    episode's variations come from it); every: keep the reset frame and every `every`-th
    control step's, T = length // every + 1; steps: stop after this many control steps
    (episodes end at 1000 anyway, or on a fall); init_noise / action_noise / friction /
    mass / strength / length: override the controller's variation levels (None: its own); shadows: draw MuJoCo's shadows. Off by
    default: the shadow map spans the model's extent, which the 2000 m floor makes 400 m,
    so the robots' shadows come out invisible, while the 4096^2 shadow pass makes a frame
    2-3.5x slower on llvmpipe.
    info: task, episode_seed, episode_return, length, ended ("terminated", "time limit",
    "steps=N"), frames, every, frame_dt (simulated seconds between frames), width, height,
    backend, render_seconds, first_frame_seconds (GL start-up included), total_seconds.
    """
    frames = []
    info = record_episode(controller, frames.append, **settings)
    return np.stack(frames), info
