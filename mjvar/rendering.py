"""Rendering one episode of a controller off-screen, frame by frame, from the robot's
"track" camera: the OpenGL backend choice and the episode loop. Rendering changes only
the model's visual settings, never its physics: the near clipping plane is pulled in (see
``_fit_view``) and shadows are off unless asked for.

OpenGL backend. dm_control fixes its OpenGL platform the first time its rendering module
is imported (``dm_control.mujoco`` imports it, and so does ``mjvar.tasks``), and with
``MUJOCO_GL=egl`` that import itself fails when no EGL display can be initialised, leaving
no way back in the same process. So this module imports nothing of dm_control or
``mjvar.tasks`` at module level, and :func:`select_gl_backend` decides first: MUJOCO_GL
unset means egl; egl is tried by rendering one frame in a subprocess, and if that fails
the reason is printed and MUJOCO_GL / PYOPENGL_PLATFORM are set to osmesa (software
rendering). Other modules that want videos call :func:`select_gl_backend` before they
import ``mjvar.tasks``; when dm_control is already loaded it keeps the backend it has.
"""
from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from typing import Callable, Dict, Optional

import numpy as np

from mjvar.cli import UsageError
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


def probe_gl(backend: str, timeout: float = 120.0) -> Optional[str]:
    """Try to render one frame with MUJOCO_GL=`backend` in a fresh process.

    Returns None when it worked, else a one-line reason (the probe's last error line).
    """
    env = dict(os.environ, MUJOCO_GL=backend)
    if env.get("PYOPENGL_PLATFORM", backend) != backend:  # dm_control refuses a mismatch
        del env["PYOPENGL_PLATFORM"]
    try:
        proc = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                              text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return f"rendering one frame took longer than {timeout:.0f} s"
    if proc.returncode == 0:
        return None
    lines = [ln.strip() for ln in proc.stderr.splitlines() if ln.strip()]
    return lines[-1] if lines else f"probe exited with status {proc.returncode}"


def select_gl_backend(verbose: bool = True) -> str:
    """Choose and export the OpenGL backend before dm_control is imported; returns its name.

    MUJOCO_GL unset or egl: egl if it renders, else osmesa, with the reason on stderr.
    Any other MUJOCO_GL value (osmesa, glfw) is respected as is. Decided once per process.
    """
    global _backend
    if _backend is not None:
        return _backend
    loaded = sys.modules.get("dm_control._render")
    if loaded is not None:  # too late to choose: use what dm_control already has
        _backend = loaded.BACKEND or "none"
        return _backend
    requested = os.environ.get("MUJOCO_GL", "").strip().lower() or "egl"
    if requested == "egl":
        why = probe_gl("egl")
        if why is None:
            os.environ["MUJOCO_GL"] = "egl"
            if os.environ.get("PYOPENGL_PLATFORM") not in (None, "egl"):
                os.environ["PYOPENGL_PLATFORM"] = "egl"
        else:
            if verbose:
                print(f"mjvar.render: EGL failed ({why}); falling back to OSMesa "
                      "(software rendering, MUJOCO_GL=osmesa)", file=sys.stderr, flush=True)
            os.environ["MUJOCO_GL"] = "osmesa"
            os.environ["PYOPENGL_PLATFORM"] = "osmesa"
    else:
        os.environ["MUJOCO_GL"] = requested
    _backend = os.environ["MUJOCO_GL"]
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


def _cannot_render(e: Exception) -> str:
    backend = select_gl_backend()
    msg = f"OpenGL backend {backend!r} cannot render ({type(e).__name__}: {e})"
    if backend not in ("egl", "osmesa"):
        msg += ("; dm_control was imported before mjvar.render.select_gl_backend() could pick "
                "a headless backend: set MUJOCO_GL=egl (or osmesa) before importing mjvar.tasks")
    return msg


# ---- episodes ----------------------------------------------------------------------------

def check_episode_args(width, height, seed, every, steps, init_noise, action_noise) -> None:
    for name, v, lo, hi in (("width", width, 2, MAX_SIDE), ("height", height, 2, MAX_SIDE),
                            ("every", every, 1, None), ("steps", steps, 1, EPISODE_STEPS),
                            ("seed", seed, 0, SEED_HIGH)):
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)) \
                or v < lo or (hi is not None and v > hi):
            allowed = f"an integer >= {lo}" if hi is None else f"an integer in [{lo}, {hi}]"
            raise UsageError(f"{name}={v!r} is not allowed: it must be {allowed}")
    for name, v in (("width", width), ("height", height)):
        if v % 2:  # H.264 in yuv420p, the MP4 every player reads, needs even sides
            raise UsageError(f"{name}={v} is not allowed: it must be even")
    for name, v in (("init_noise", init_noise), ("action_noise", action_noise)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float, np.floating))
                              or not math.isfinite(v) or v < 0):
            raise UsageError(f"{name}={v!r} is not allowed: it must be a finite number >= 0 "
                             "(or unset: the controller's own)")


def _fit_view(model, width: int, height: int) -> None:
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


def record_episode(controller, on_frame: Callable[[np.ndarray], None], *, width: int = 640,
                   height: int = 480, seed: int = 0, every: int = 1, steps: int = EPISODE_STEPS,
                   init_noise: Optional[float] = None, action_noise: Optional[float] = None,
                   shadows: bool = False) -> Dict:
    """Run one episode of `controller`, passing each kept frame ([H, W, 3] uint8, owned by
    the callee) to `on_frame`; returns the episode's info (see :func:`render_episode`).

    Streaming keeps memory flat: a 1000-step 640x480 episode is 0.9 GB of frames.
    """
    check_episode_args(width, height, seed, every, steps, init_noise, action_noise)
    dm_mujoco = import_gl()
    import mujoco
    from mjvar.tasks.robots import CONTROL_DT

    overrides = {k: float(v) for k, v in (("init_noise", init_noise),
                                          ("action_noise", action_noise)) if v is not None}
    env = controller.environment(**overrides)
    physics = env.physics
    try:
        _fit_view(physics.model, width, height)
        env.task.next_episode_seed = int(seed)
        ts = env.reset()
        t0 = time.perf_counter()
        try:  # the first frame makes the GL contexts: where a backend that cannot render fails
            camera = dm_mujoco.Camera(physics, height=height, width=width, camera_id=CAMERA)
            camera.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = bool(shadows)
            image = camera.render().copy()  # render() returns a view of a reused buffer
        except Exception as e:
            raise RenderBackendError(_cannot_render(e)) from e
        first_s = render_s = time.perf_counter() - t0
        on_frame(image)
        frames, length, episode_return = 1, 0, 0.0

        def shoot():
            nonlocal frames, render_s
            t = time.perf_counter()
            image = camera.render().copy()
            render_s += time.perf_counter() - t
            on_frame(image)
            frames += 1

        while not ts.last() and length < steps:
            ts = env.step(controller.act(ts.observation["observations"]))
            length += 1
            episode_return += float(ts.reward)
            if length % every == 0:
                shoot()
        if ts.last():
            ended = "terminated" if ts.discount == 0 else "time limit"
        else:
            ended = f"steps={steps}"
        return dict(task=controller.task, episode_seed=env.task.episode_seed,
                    episode_return=episode_return, length=length, ended=ended, frames=frames,
                    every=every, frame_dt=CONTROL_DT * every, width=width, height=height,
                    backend=select_gl_backend(), render_seconds=render_s,
                    first_frame_seconds=first_s, total_seconds=time.perf_counter() - t0)
    finally:
        physics.free()  # GL contexts now, not at exit (OSMesa's atexit free is noisy)


def render_episode(controller, *, width: int = 640, height: int = 480, seed: int = 0,
                   every: int = 1, steps: int = EPISODE_STEPS,
                   init_noise: Optional[float] = None, action_noise: Optional[float] = None,
                   shadows: bool = False):
    """Frames [T, H, W, 3] uint8 of one episode of `controller`, and its info dict.

    seed: the episode seed (all of the episode's variations come from it).
    every: keep the reset frame and every `every`-th control step's, T = length // every + 1.
    steps: stop after this many control steps (episodes end at 1000 anyway, or on a fall).
    init_noise / action_noise: override the controller's variation levels (None: its own).
    shadows: draw MuJoCo's shadows. Off by default: the shadow map spans the model's extent,
    which the 2000 m floor makes 400 m, so the robots' shadows come out invisible, while the
    4096^2 shadow pass makes a frame 2-3.5x slower on llvmpipe.
    info: task, episode_seed, episode_return, length, ended ("terminated", "time limit",
    "steps=N"), frames, every, frame_dt (simulated seconds between frames), width, height,
    backend, render_seconds, first_frame_seconds (GL start-up included), total_seconds.
    """
    frames = []
    info = record_episode(controller, frames.append, width=width, height=height, seed=seed,
                          every=every, steps=steps, init_noise=init_noise,
                          action_noise=action_noise, shadows=shadows)
    return np.stack(frames), info
