"""Videos of a controller: one episode, rendered off-screen from the robot's "track" camera.

    python -m mjvar.render run=runs/hop     # -> runs/hop/videos/hopper_seed0.mp4
    python -m mjvar.render controller=best.npz gif=true width=320 height=240 every=2 seed=7

Keys (``key=value``; ``python -m mjvar.render help`` lists them): see ``KEYS``. Exactly one
of ``run`` (a run directory holding ``best.npz``) or ``controller`` (a controller file).
Frames are taken at the reset state and after every ``every``-th control step, so an
episode of length L gives ``L // every + 1`` frames; the default ``fps`` plays them in real
time (one control step is 0.0165 s of simulated time, 60.6 frames/s with every=1).
``tensorboard=true`` adds the clip to ``<run>/tb`` as an animated GIF image summary under
the tag ``videos/best_seed<seed>``, at global step ``meta["steps"]`` of the controller.
Rendering changes only the model's visual settings, never its physics: the near clipping
plane is pulled in (see ``_fit_view``) and shadows are off unless ``shadows=true``.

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

import dataclasses
import io
import math
import os
import pathlib
import subprocess
import sys
import time
from typing import Callable, Dict, Optional, Sequence

import numpy as np

from mjvar.variations import EPISODE_STEPS

CAMERA = "track"          # every robot's MJCF has this trackcom camera
MAX_SIDE = 8192           # beyond this, MuJoCo's offscreen buffer is not worth trying
NEAR_CLIP = 0.05          # metres: the farthest the near clipping plane may be from the camera
TB_TAG = "videos/best_seed{seed}"


class UsageError(ValueError):
    """A problem with what the user asked for; the CLI prints it and exits with status 2."""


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


def _import_gl():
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

def _check_episode_args(width, height, seed, every, steps, init_noise, action_noise) -> None:
    for name, v, lo, hi in (("width", width, 2, MAX_SIDE), ("height", height, 2, MAX_SIDE),
                            ("every", every, 1, None), ("steps", steps, 1, EPISODE_STEPS),
                            ("seed", seed, 0, 2**31 - 1)):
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
    _check_episode_args(width, height, seed, every, steps, init_noise, action_noise)
    dm_mujoco = _import_gl()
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


# ---- video files -------------------------------------------------------------------------

class VideoWriteError(OSError):
    """The video on disk is not the video that was rendered (a full disk, a killed ffmpeg)."""


def check_mp4(path, frames: int) -> None:
    """The MP4 at `path` decodes to `frames` frames, or VideoWriteError: ffmpeg can stop
    writing (disk full) without the writer noticing, leaving an unplayable stub."""
    import imageio_ffmpeg
    try:
        n, _ = imageio_ffmpeg.count_frames_and_secs(str(path))
    except (RuntimeError, OSError, ValueError) as e:
        raise VideoWriteError(f"{path} is not a playable video ({' '.join(str(e).split())[:200]}); "
                              "is the disk full?") from None
    if n != frames:
        raise VideoWriteError(f"{path} holds {n} of the {frames} rendered frames; is the disk full?")


class _Mp4Writer:
    """H.264 in yuv420p, which every player reads; frames are streamed to ffmpeg, and the
    file is checked to hold them all when it is closed."""

    def __init__(self, path: pathlib.Path, fps: float):
        import imageio.v2 as imageio
        self.path, self.frames, self._closed = pathlib.Path(path), 0, False
        self._w = imageio.get_writer(path, format="FFMPEG", mode="I", fps=fps, codec="libx264",
                                     pixelformat="yuv420p", quality=8, macro_block_size=1,
                                     ffmpeg_log_level="error")

    def append(self, frame: np.ndarray) -> None:
        self._w.append_data(frame)
        self.frames += 1

    def close(self, check: bool = True) -> None:
        if self._closed:
            return
        self._closed = True
        self._w.close()
        if check:
            check_mp4(self.path, self.frames)


class GifEncoder:
    """An endlessly looping animated GIF, built frame by frame.

    Each frame is palettised (median cut, 256 colours) as it arrives, so a long clip holds
    a third of its RGB size. GIF delays are whole centiseconds and players slow down
    delays under 0.02 s, so playback is at most 50 frames/s (a 60.6 frames/s clip plays
    at 0.83x). Pillow merges identical consecutive frames into one longer frame.
    fast: palettise with Pillow's fast octree instead (about 10x quicker, slightly coarser
    colours; the training's clips use it).
    """

    def __init__(self, fast: bool = False):
        from PIL import Image
        self._images = []
        self._method = Image.Quantize.FASTOCTREE if fast else Image.Quantize.MEDIANCUT

    def append(self, frame: np.ndarray) -> None:
        from PIL import Image
        self._images.append(Image.fromarray(frame).quantize(256, method=self._method))

    def to_bytes(self, fps: float) -> bytes:
        if not self._images:
            raise ValueError("a GIF needs at least one frame")
        out = io.BytesIO()
        first, *rest = self._images
        first.save(out, format="GIF", save_all=True, append_images=rest, loop=0,
                   duration=max(20.0, 1000.0 / fps))
        return out.getvalue()


def gif_bytes(frames: Sequence[np.ndarray], fps: float) -> bytes:
    """Frames [T, H, W, 3] uint8 as an animated GIF (see :class:`GifEncoder`)."""
    gif = GifEncoder()
    for frame in frames:
        gif.append(np.ascontiguousarray(frame))
    return gif.to_bytes(fps)


def _check_fps(fps) -> float:
    if isinstance(fps, bool) or not isinstance(fps, (int, float, np.floating)) \
            or not math.isfinite(fps) or fps <= 0:
        raise UsageError(f"fps={fps!r} is not allowed: it must be a finite number > 0")
    return float(fps)


def write_video(frames, path, fps: float) -> pathlib.Path:
    """Write frames [T, H, W, 3] uint8 to `path`: H.264 MP4 for .mp4, animated GIF for .gif."""
    path = pathlib.Path(path)
    fps = _check_fps(fps)
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8 or len(frames) == 0:
        raise ValueError(f"frames must be a non-empty uint8 array [T, H, W, 3], got "
                         f"{frames.dtype} {frames.shape}")
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gif":
        path.write_bytes(gif_bytes(frames, fps))
    elif path.suffix.lower() == ".mp4":
        if frames.shape[1] % 2 or frames.shape[2] % 2:
            raise ValueError(f"MP4 frames need even height and width, got {frames.shape[1:3]}")
        writer = _Mp4Writer(path, fps)
        try:
            for frame in frames:
                writer.append(frame)
        except BaseException:
            writer.close(check=False)
            raise
        writer.close()
    else:
        raise ValueError(f"video path {path} must end in .mp4 or .gif")
    return path


def add_video_to_tensorboard(tb_dir, tag: str, gif: bytes, width: int, height: int,
                             global_step: int = 0) -> None:
    """Add an animated GIF to TensorBoard as the record SummaryWriter.add_video writes (an
    image summary holding a GIF). add_video itself needs moviepy, and moviepy<2 at that
    (it imports moviepy.editor); building the same record from our own GIF avoids both."""
    from tensorboard.compat.proto.summary_pb2 import Summary
    from torch.utils.tensorboard import SummaryWriter
    image = Summary.Image(height=height, width=width, colorspace=3, encoded_image_string=gif)
    writer = SummaryWriter(log_dir=str(tb_dir))
    try:
        writer._get_file_writer().add_summary(Summary(value=[Summary.Value(tag=tag, image=image)]),
                                              global_step)
    finally:
        writer.close()


# ---- command line ------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class RenderConfig:
    """The command line's keys as typed values (meanings in ``KEYS``)."""

    run: Optional[pathlib.Path] = None
    controller: Optional[pathlib.Path] = None
    out: Optional[pathlib.Path] = None
    gif: bool = False
    tensorboard: bool = False
    width: int = 640
    height: int = 480
    fps: Optional[float] = None
    every: int = 1
    seed: int = 0
    steps: int = EPISODE_STEPS
    init_noise: Optional[float] = None
    action_noise: Optional[float] = None
    shadows: bool = False


def _parse_bool(s: str) -> bool:
    v = s.strip().lower()
    if v in ("true", "yes", "on", "1"):
        return True
    if v in ("false", "no", "off", "0"):
        return False
    raise ValueError("expected true or false")


def _parse_int(s: str) -> int:
    return int(s.strip())


def _parse_float(s: str) -> float:
    return float(s.strip())


def _optional(parse):
    return lambda s: None if s.strip().lower() in ("", "none", "null") else parse(s)


def _parse_path(s: str) -> pathlib.Path:
    if not s.strip():
        raise ValueError("expected a path")
    return pathlib.Path(s).expanduser()


KEYS = {
    "run": (_parse_path, "run directory; renders its best.npz"),
    "controller": (_parse_path, "controller file (.npz) to render instead of run="),
    "out": (_parse_path, "MP4 path (default <run>/videos/<task>_seed<seed>.mp4, "
                         "or <controller dir>/<stem>_<task>_seed<seed>.mp4)"),
    "gif": (_parse_bool, "also write an animated GIF beside the MP4 (default false)"),
    "tensorboard": (_parse_bool, "also add the clip to <run>/tb, or tb/ beside controller= "
                                 "(default false)"),
    "width": (_parse_int, "frame width in pixels, even (default 640)"),
    "height": (_parse_int, "frame height in pixels, even (default 480)"),
    "fps": (_optional(_parse_float), "playback frames/s (default real time, 1/(0.0165*every))"),
    "every": (_parse_int, "keep every N-th control step's frame (default 1)"),
    "seed": (_parse_int, "episode seed (default 0)"),
    "steps": (_parse_int, f"at most this many control steps (default {EPISODE_STEPS})"),
    "init_noise": (_optional(_parse_float), "initial-posture noise (default: the controller's)"),
    "action_noise": (_optional(_parse_float), "action noise (default: the controller's)"),
    "shadows": (_parse_bool, "draw shadows (default false: invisible in these models, and slow "
                             "on software GL)"),
}


def usage() -> str:
    lines = ["usage: python -m mjvar.render run=DIR | controller=FILE [key=value ...]", "keys:"]
    lines += [f"  {k:<13}{doc}" for k, (_, doc) in KEYS.items()]
    return "\n".join(lines)


def parse_args(argv: Sequence[str]) -> RenderConfig:
    """`key=value` arguments into a RenderConfig; UsageError on anything not allowed."""
    values = {}
    for arg in argv:
        key, sep, raw = arg.partition("=")
        key = key.strip().lstrip("+")  # accept Hydra's +key=value spelling too
        if not sep:
            raise UsageError(f"argument {arg!r} is not key=value; keys: {', '.join(KEYS)}")
        if key not in KEYS:
            raise UsageError(f"unknown key {key!r}; allowed keys: {', '.join(KEYS)}")
        if key in values:
            raise UsageError(f"key {key!r} given twice")
        parse, doc = KEYS[key]
        try:
            values[key] = parse(raw)
        except ValueError:
            raise UsageError(f"{key}={raw!r} is not allowed: {doc}") from None
    cfg = RenderConfig(**values)
    if (cfg.run is None) == (cfg.controller is None):
        raise UsageError("give exactly one of run=DIR (a run directory with best.npz) "
                         "or controller=FILE")
    if cfg.out is not None and cfg.out.suffix.lower() != ".mp4":
        raise UsageError(f"out={cfg.out} is not allowed: it must end in .mp4 "
                         "(gif=true writes the .gif beside it)")
    if cfg.fps is not None:
        _check_fps(cfg.fps)
    _check_episode_args(cfg.width, cfg.height, cfg.seed, cfg.every, cfg.steps, cfg.init_noise,
                        cfg.action_noise)
    return cfg


def controller_path(cfg: RenderConfig) -> pathlib.Path:
    """The controller file to render, checked to exist (before any GL or model work)."""
    if cfg.run is not None:
        if not cfg.run.is_dir():
            raise UsageError(f"run directory {cfg.run} does not exist")
        path = cfg.run / "best.npz"
        if not path.is_file():
            raise UsageError(f"run directory {cfg.run} has no best.npz (no controller saved yet?)")
        return path
    if not cfg.controller.is_file():
        raise UsageError(f"controller file {cfg.controller} does not exist")
    return cfg.controller


def default_out(cfg: RenderConfig, task: str) -> pathlib.Path:
    if cfg.out is not None:
        return cfg.out
    if cfg.run is not None:
        return cfg.run / "videos" / f"{task}_seed{cfg.seed}.mp4"
    return cfg.controller.parent / f"{cfg.controller.stem}_{task}_seed{cfg.seed}.mp4"


def _global_step(meta: dict) -> int:
    for key in ("steps", "generation"):
        v = meta.get(key)
        if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
            return int(v)
    return 0


def run(cfg: RenderConfig) -> Dict:
    path = controller_path(cfg)
    _import_gl()  # chooses the backend before mjvar.tasks pulls in dm_control
    from mjvar.checkpoint import check_belongs_to_run, load_controller
    try:
        controller = load_controller(path)
        if cfg.run is not None:
            check_belongs_to_run(controller, path, cfg.run)
    except (ValueError, FileNotFoundError) as e:
        raise UsageError(str(e)) from None
    out = default_out(cfg, controller.task)
    out.parent.mkdir(parents=True, exist_ok=True)
    gif = GifEncoder() if cfg.gif or cfg.tensorboard else None
    from mjvar.tasks.robots import CONTROL_DT
    fps = cfg.fps if cfg.fps is not None else 1.0 / (CONTROL_DT * cfg.every)
    # written beside `out` and renamed at the end, so a failed render leaves no half video
    partial = out.with_name(out.stem + ".partial.mp4")
    mp4 = _Mp4Writer(partial, fps)
    try:
        def on_frame(frame):
            mp4.append(frame)
            if gif is not None:
                gif.append(frame)
        info = record_episode(controller, on_frame, width=cfg.width, height=cfg.height,
                              seed=cfg.seed, every=cfg.every, steps=cfg.steps,
                              init_noise=cfg.init_noise, action_noise=cfg.action_noise,
                              shadows=cfg.shadows)
        mp4.close()
        os.replace(partial, out)
    except BaseException:
        mp4.close(check=False)
        partial.unlink(missing_ok=True)
        raise
    info.update(path=str(out), fps=fps)
    rate = (info["frames"] - 1) / max(info["render_seconds"] - info["first_frame_seconds"], 1e-9)
    print(f"mjvar.render: wrote {out} ({info['frames']} frames, {cfg.width}x{cfg.height}, "
          f"{fps:.2f} fps; backend {info['backend']} rendered {rate:.1f} frames/s after the first)")
    gif_data = gif.to_bytes(fps) if gif is not None else None
    if cfg.gif:
        gif_path = out.with_suffix(".gif")
        gif_path.write_bytes(gif_data)
        info["gif"] = str(gif_path)
        print(f"mjvar.render: wrote {gif_path}")
    if cfg.tensorboard:
        tb_dir = (cfg.run if cfg.run is not None else path.parent) / "tb"
        tag, step = TB_TAG.format(seed=cfg.seed), _global_step(controller.meta)
        add_video_to_tensorboard(tb_dir, tag, gif_data, cfg.width, cfg.height, step)
        info["tensorboard"] = str(tb_dir)
        print(f"mjvar.render: added {tag} to {tb_dir} (step {step})")
    print(f"mjvar.render: episode return {info['episode_return']:.3f}, length {info['length']} "
          f"steps ({info['ended']}), {controller.task}, seed {info['episode_seed']}")
    return info


def main(argv: Optional[Sequence[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if any(a in ("help", "-h", "--help") for a in argv):
        print(usage())
        return 0
    from mjvar.cli import run_guarded

    def render_one():
        try:
            run(parse_args(argv))
        except UsageError as e:
            print(f"mjvar.render: error: {e}", file=sys.stderr)
            return 2
        except (RenderBackendError, VideoWriteError) as e:
            print(f"mjvar.render: error: {e}", file=sys.stderr)
            return 1
        return 0
    return run_guarded("mjvar.render", render_one)


if __name__ == "__main__":
    sys.exit(main())
